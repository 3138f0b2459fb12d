"""ANCF cable engine (SPEC section 5): Gerstmayr-Shabana cable elements, generalised-alpha integration.

``element`` (shape functions, mass, forces), ``linalg`` (block Cholesky), ``model`` (discretisation and
folded initial state), ``kernel`` (time integration), ``engine`` (:class:`~sim.ancf.engine.AncfStepper`).
"""
