# expect: water.radius
water: {radius: 0}
