# expect: a JAX backend
backend: native
derivatives: [frequency]
