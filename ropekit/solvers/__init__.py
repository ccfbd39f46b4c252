"""Solvers that advance a State: static Newton with load stepping, and tangent eigenvalues."""
