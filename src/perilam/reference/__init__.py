"""Independent references for verification: continuum FEM (``fem``).

Nothing in the PD engine imports this package; it needs the test extras
(``pip install -e '.[test]'``: scikit-fem, triangle).
"""
from .fem import PlateSolution, plate_mesh, solve_plate

__all__ = ["PlateSolution", "plate_mesh", "solve_plate"]
