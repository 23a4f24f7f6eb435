# expect: chunk_seconds 0.0 must be a positive number or 'off'
sim: {chunk_seconds: 0}
