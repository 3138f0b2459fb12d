"""Mass-spring (lumped-mass) engine, SPEC section 4."""
