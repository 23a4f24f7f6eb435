# expect: water.n_strips
water: {n_strips: 0}
