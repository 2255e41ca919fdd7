"""The closed-form hand-eye solvers, one module each, behind one signature.

``A X = X B`` from relative motions (``(M, 8)`` unit dual quaternions):

- :mod:`.daniilidis`: the seed's method (Daniilidis 1999), step by step;
- :mod:`.tsai` (Tsai and Lenz 1989), :mod:`.park` (Park and Martin 1994),
  :mod:`.horaud` (Horaud and Dornaika 1995), :mod:`.andreff` (Andreff, Horaud and
  Espiau 1999).

With the camera's translations known only up to a factor s (monocular SLAM, structure
from motion): :mod:`.andreff_scaled` (Andreff, Horaud and Espiau 2001), X and s together
(:func:`~.andreff_scaled.solve_andreff_scaled`; not a ``method=``, it serves
``calibrate(..., camera_scale="estimate")``).

``A X = Y B`` from absolute poses (``(N, 8)``): :mod:`.shah` (Shah 2013) and :mod:`.li`
(Li, Wang and Wu 2010).

What the solvers share (input checks, signs, rank tests) is in :mod:`._steps`.  A new
solver is one module with a ``solve_<name>(A, B)`` function, registered in
:data:`AXXB_SOLVERS` or :data:`AXYB_SOLVERS` below; ``calibrate(method=...)`` and the
command line then offer it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from .andreff import solve_andreff
from .daniilidis import solve_daniilidis
from .horaud import solve_horaud
from .li import solve_li
from .park import solve_park
from .shah import solve_shah
from .tsai import solve_tsai

__all__ = ["AXXB_SOLVERS", "AXYB_SOLVERS", "AxxbSolver", "AxybSolver"]

Array = NDArray[np.float64]
#: ``solver(A, B) -> (x, singular_values or None)``: X of ``A_k X = X B_k`` as a unit dual quaternion ``(8,)``.
AxxbSolver = Callable[[Array, Array], tuple[Array, Array | None]]
#: ``solver(A, B) -> (x, y)``: X and Y of ``A_i X = Y B_i`` as unit dual quaternions ``(8,)``.
AxybSolver = Callable[[Array, Array], tuple[Array, Array]]


def _daniilidis(A: Array, B: Array) -> tuple[Array, Array | None]:
    solution = solve_daniilidis(A, B)
    return solution.X, solution.singular_values


def _without_singular_values(solve: Callable[[Array, Array], Array]) -> AxxbSolver:
    def solver(A: Array, B: Array) -> tuple[Array, Array | None]:
        return solve(A, B), None

    return solver


#: The ``A X = X B`` solvers by method name.
AXXB_SOLVERS: dict[str, AxxbSolver] = {
    "daniilidis": _daniilidis,
    "tsai": _without_singular_values(solve_tsai),
    "park": _without_singular_values(solve_park),
    "horaud": _without_singular_values(solve_horaud),
    "andreff": _without_singular_values(solve_andreff),
}
#: The ``A X = Y B`` solvers by method name.
AXYB_SOLVERS: dict[str, AxybSolver] = {"shah": solve_shah, "li": solve_li}
