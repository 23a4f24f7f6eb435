# expect: a differentiable backend (exact or mjx-soft)
backend: native
derivatives: [frequency]
