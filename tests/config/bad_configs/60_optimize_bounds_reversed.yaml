# expect: radius = [0.03, 0.02]: low must be below high
optimize: {bounds: {radius: [0.03, 0.02]}}
