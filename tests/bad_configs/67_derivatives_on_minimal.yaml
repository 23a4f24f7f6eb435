# expect: backend mjx
backend: minimal
derivatives: [frequency]
