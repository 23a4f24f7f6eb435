# expect: Grashof
robot: {links: {l2: 0.09}}
