"""Orbit mechanics: frames, Kepler propagation, the chaser's reference orbit and the perturbing forces."""
