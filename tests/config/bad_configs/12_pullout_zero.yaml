# expect: not in (0, 1]
water: {footpads: {rigid: 0.0}}
