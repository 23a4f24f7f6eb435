# expect: no longer exists
backend: minimal
