# expect: not in (0, 1]
water: {footpads: {rigid: 1.0, floppy: 1.5}}
