# expect: vertical.settle_cycles
vertical: {settle_cycles: 0}
