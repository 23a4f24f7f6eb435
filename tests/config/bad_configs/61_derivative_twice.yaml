# expect: names a parameter twice
derivatives: [radius, water.radius]
