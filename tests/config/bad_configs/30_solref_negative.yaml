# expect: solref
sim: {solref: [-0.002, 1]}
