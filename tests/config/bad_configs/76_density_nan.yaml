# expect: water.density: is not a number (.nan); give a finite value
water: {density: .nan}
