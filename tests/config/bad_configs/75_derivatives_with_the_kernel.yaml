# expect: with sim.water_kernel xla
sim: {water_kernel: pallas}
derivatives: [frequency]
