"""Batched self-collision checking: the front users call (:mod:`.checker`), its compiled kernels
(:mod:`.kernels`), the exact tier (:mod:`.exact`) and motion checks (:mod:`.motion`)."""
