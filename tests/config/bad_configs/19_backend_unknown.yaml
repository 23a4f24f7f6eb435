# expect: backend
backend: quantum
