# expect: host_memory_mb -5.0 must be a positive number
sim: {host_memory_mb: -5}
