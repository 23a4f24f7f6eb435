# expect: a mapping is required
- frequency
- height
