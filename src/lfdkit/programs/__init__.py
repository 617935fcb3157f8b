"""Program induction from execution traces: Neural Programmer-Interpreters (:mod:`.npi`).

Nothing else in lfdkit imports this package; it needs the ``neural`` extra (torch, safetensors)
only for learning, not for the environments and trace generators.
"""
