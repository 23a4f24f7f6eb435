# expect: sim.water_kernel: Input should be 'xla' or 'pallas'
sim: {water_kernel: triton}
