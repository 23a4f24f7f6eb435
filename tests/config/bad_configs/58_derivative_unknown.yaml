# expect: 'pad_size' is not a design parameter (allowed: run.frequency (frequency)
derivatives: [radius, pad_size]
