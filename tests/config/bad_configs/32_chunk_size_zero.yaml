# expect: chunk_size
sim: {chunk_size: 0}
