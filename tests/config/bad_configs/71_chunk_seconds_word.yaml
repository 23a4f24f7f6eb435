# expect: sim.chunk_seconds.float: Input should be a valid number
sim: {chunk_seconds: soon}
