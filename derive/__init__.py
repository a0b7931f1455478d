"""navservo.derive: the symbolic side of navservo (SymPy model, CasADi code generation, proofs).

Needs the ``derive`` extra (sympy, casadi, jinja2, pinned).  The runtime package
``navservo`` never imports this one.
"""
