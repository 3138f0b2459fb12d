"""Capture: a rigid target body, contact between it and the net, and the capture outcome (SPEC section 9).

Modules: :mod:`target` (the scenario sections), :mod:`rigid_body` (6-DOF kernels), :mod:`geometry` (closest
points), :mod:`contact` (the contact force law and the pass over nodes and cable segments), :mod:`coupling`
(the target's part of the mass-spring force evaluation), :mod:`outcome` (the capture rule and its metrics).
"""
