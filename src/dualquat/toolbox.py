"""The seed's MATLAB names, as thin functions over the library.

The seed document works in MATLAB with the "Robotics Dual Quaternion Toolbox"
(``dqmultiply``, ``dqconj``, ``dqdisp``, ``tform2dq``, ``dq2tform``, ...),
MATLAB's ``rotx`` / ``roty`` / ``rotz``, ``rotm2quat`` and ``rotm2axang``, and
its own ``myDual*`` helpers.  This module gives each of them the same name in
Python, so that the seed's script reads almost line for line::

    dq1 = [1, 2, 3, 4, 5, 6, 7, 8]
    dqdisp(dq1)                      # (1 + 2i + 3j + 4k) + ε(5 + 6i + 7j + 8k)
    dq3 = dqmultiply(dq1, dq2)
    R = rotx(0.1) @ roty(-0.2) @ rotz(0.3)
    dqR1 = tform2dq(T)
    disp("dqR1", dqR1)               # what MATLAB shows for  dqR1 = tform2dq(T)

Every function only shapes arguments and calls :mod:`dualquat.quaternion`,
:mod:`dualquat.dual_number` or :mod:`dualquat.dual_quaternion`; the maths, the
checks and the error messages are the library's.

Conventions
-----------
- A dual quaternion is a ``(8,)`` array ``(rw, rx, ry, rz, dw, dx, dy, dz)`` (the
  seed's ``1-by-8`` row), a batch is ``(N, 8)`` (one row per dual quaternion);
  any ``(..., 8)`` array works.
- A transform is ``(4, 4)``, a batch ``(N, 4, 4)`` (numpy's first axis for the
  batch, where MATLAB would use ``4-by-4-by-N``); likewise rotations ``(N, 3, 3)``.
- Quaternions are ``(w, x, y, z)``, scalar first, Hamilton product; a transform
  ``T = [R t; 0 1]`` is ``q + ε ½ (0, t) q``.
- Angles are in radians (the seed's ``rotx(0.1)``).

The seed script's own helpers are the library functions under their seed names
(the same objects, not copies):

=================== ====================================================
seed name           library function
=================== ====================================================
``myDualProd``      :func:`dualquat.dual_number.multiply`
``myDualSum``       :func:`dualquat.dual_number.add`
``myDualProdVect``  :func:`dualquat.dual_number.vector_scale`
``myDualSumVect``   :func:`dualquat.dual_number.add` (a ``(3, 2)`` dual
                    vector is three dual numbers)
``myDualCrossVect`` :func:`dualquat.dual_number.vector_cross`
``myDualDotProd``   :func:`dualquat.dual_number.vector_dot`
``myDualScalarPart`` :func:`dualquat.dual_quaternion.scalar_part`
``myDualVectorPart`` :func:`dualquat.dual_quaternion.vector_part`
``myDualQuat``      :func:`dualquat.dual_quaternion.from_scalar_vector`
=================== ====================================================

Dual numbers are ``(..., 2)`` arrays ``(a, b)``; dual vectors ``(..., 3, 2)``
arrays (rows x, y, z; columns real, dual), the layout of the seed's helpers.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import dual_number
from . import dual_quaternion as dqm
from . import quaternion as quat
from ._validation import UNIT_TOL, as_float_array
from .dual_quaternion import ConjugateKind, DualQuaternion
from .errors import DualQuatError

__all__ = [
    "disp",
    "dq2tform",
    "dqconj",
    "dqdisp",
    "dqinv",
    "dqisunit",
    "dqmultiply",
    "dqnorm",
    "dqnormalize",
    "matlab_short",
    "myDualCrossVect",
    "myDualDotProd",
    "myDualProd",
    "myDualProdVect",
    "myDualQuat",
    "myDualScalarPart",
    "myDualSum",
    "myDualSumVect",
    "myDualVectorPart",
    "rotm2axang",
    "rotm2quat",
    "rotx",
    "roty",
    "rotz",
    "tform2dq",
]

Array = NDArray[np.floating[Any]]

_X_AXIS = np.array([1.0, 0.0, 0.0])
_Y_AXIS = np.array([0.0, 1.0, 0.0])
_Z_AXIS = np.array([0.0, 0.0, 1.0])


# -- the Robotics Dual Quaternion Toolbox -------------------------------------------------
def dqmultiply(a: ArrayLike, b: ArrayLike) -> Array:
    """Dual-quaternion product ``a * b`` (toolbox: ``dqmultiply(a, b)``).

    Parameters
    ----------
    a, b : array_like, shape (8,) or (N, 8)
        Dual quaternions ``(rw, rx, ry, rz, dw, dx, dy, dz)``; a single one
        broadcasts against a batch.

    Returns
    -------
    ndarray, shape (8,) or (N, 8)
        ``A C + ε (A D + B C)`` for ``a = A + εB``, ``b = C + εD``; for rigid
        transforms, the transform ``T_a @ T_b``.

    See Also
    --------
    dualquat.dual_quaternion.multiply

    Examples
    --------
    >>> dqmultiply([1, 2, 3, 4, 5, 6, 7, 8], [2, 1, 4, 7, 1, 2, 3, 1])
    array([-40.,  10.,   0.,  20., -96.,  29.,  12.,  73.])
    """
    return dqm.multiply(a, b)


def dqconj(dq: ArrayLike, kind: ConjugateKind = "quaternion") -> Array:
    """Conjugate of dual quaternions (toolbox: ``dqconj(dq)``).

    Parameters
    ----------
    dq : array_like, shape (8,) or (N, 8)
        Dual quaternions ``(rw, rx, ry, rz, dw, dx, dy, dz)``.
    kind : {"quaternion", "dual", "both"}, optional
        The default is the seed's conjugate ``q* + ε q'*``, the inverse of a unit
        dual quaternion; see :func:`dualquat.dual_quaternion.conjugate` for the
        other two.

    Returns
    -------
    ndarray, shape (8,) or (N, 8)

    Examples
    --------
    >>> dqconj([1, 2, 3, 4, 5, 6, 7, 8])
    array([ 1., -2., -3., -4.,  5., -6., -7., -8.])
    """
    return dqm.conjugate(dq, kind)


def dqdisp(dq: ArrayLike) -> None:
    """Print dual quaternions in the seed's line format (toolbox: ``dqdisp(dq)``).

    One line per dual quaternion, ``(w + xi + yj + zk) + ε(w' + x'i + y'j + z'k)``,
    each component as MATLAB's ``num2str`` shows it; this is
    ``print(DualQuaternion(dq))``.

    Parameters
    ----------
    dq : array_like, shape (8,) or (N, 8)
        Dual quaternions ``(rw, rx, ry, rz, dw, dx, dy, dz)``.

    Returns
    -------
    None
        The function only prints, as the MATLAB one does.

    Notes
    -----
    A negative component prints as ``+ -0.10602j``, as the toolbox prints it in
    the seed's screw and hand-eye examples.

    Examples
    --------
    >>> dqdisp([1, 2, 3, 4, 5, 6, 7, 8])
    (1 + 2i + 3j + 4k) + ε(5 + 6i + 7j + 8k)
    """
    print(str(DualQuaternion(dq)))


def tform2dq(T: ArrayLike, tol: float = UNIT_TOL) -> Array:
    """Unit dual quaternions of rigid transforms (toolbox: ``tform2dq(T)``).

    Parameters
    ----------
    T : array_like, shape (4, 4) or (N, 4, 4)
        Homogeneous transforms ``[R t; 0 1]``.
    tol : float, optional
        Tolerance of the rotation and bottom-row checks.

    Returns
    -------
    ndarray, shape (8,) or (N, 8)
        ``q + ε ½ (0, t) q`` with the real part's ``w >= 0``.

    Raises
    ------
    NotRotationError
        If a matrix is not a rigid transform within `tol`.

    See Also
    --------
    dualquat.dual_quaternion.from_matrix
    """
    return dqm.from_matrix(T, tol)


def dq2tform(dq: ArrayLike, tol: float = UNIT_TOL) -> Array:
    """Homogeneous transforms of unit dual quaternions (toolbox: ``dq2tform(dq)``).

    Parameters
    ----------
    dq : array_like, shape (8,) or (N, 8)
        Unit dual quaternions; ``dq`` and ``-dq`` give the same transform.
    tol : float, optional
        Tolerance of the unit check.

    Returns
    -------
    ndarray, shape (4, 4) or (N, 4, 4)
        ``[R(q) t; 0 1]``.

    Raises
    ------
    NotUnitError
        If a dual quaternion is not unit within `tol` (the toolbox raises an
        error too).

    See Also
    --------
    dualquat.dual_quaternion.as_matrix
    """
    return dqm.as_matrix(dq, tol)


def dqnorm(dq: ArrayLike) -> Array:
    """Dual norm of dual quaternions (toolbox: ``dqnorm(dq)``).

    Parameters
    ----------
    dq : array_like, shape (8,) or (N, 8)
        Dual quaternions with a non-zero real part.

    Returns
    -------
    ndarray, shape (2,) or (N, 2)
        The dual number ``|q| + ε (q . q') / |q|``; ``(1, 0)`` for unit dual
        quaternions.

    Raises
    ------
    ZeroNormError
        If a real part is zero.

    Notes
    -----
    The MATLAB toolbox returns its norm as a 1-by-8 array (its ``dqisunit``
    compares it with ``[1 0 0 0 0 0 0 0]``); this returns the dual number itself.

    See Also
    --------
    dualquat.dual_quaternion.norm
    """
    return dqm.norm(dq)


def dqinv(dq: ArrayLike) -> Array:
    """Multiplicative inverse of dual quaternions (toolbox: ``dqinv(dq)``).

    Parameters
    ----------
    dq : array_like, shape (8,) or (N, 8)
        Dual quaternions with a non-zero real part.

    Returns
    -------
    ndarray, shape (8,) or (N, 8)
        ``q⁻¹ - ε q⁻¹ q' q⁻¹``: :func:`dqconj` for unit dual quaternions, the
        inverse matrix for rigid transforms.

    Raises
    ------
    ZeroNormError
        If a real part is zero.

    See Also
    --------
    dualquat.dual_quaternion.inverse
    """
    return dqm.inverse(dq)


def dqnormalize(dq: ArrayLike) -> Array:
    """Unit dual quaternions ``dq / |dq|`` (toolbox: ``dqnormalize(dq)``).

    Parameters
    ----------
    dq : array_like, shape (8,) or (N, 8)
        Dual quaternions with a non-zero real part.

    Returns
    -------
    ndarray, shape (8,) or (N, 8)
        The division by the dual norm: ``|q| = 1`` and ``q . q' = 0``.

    Raises
    ------
    NonFiniteError, ZeroNormError
        For NaN or inf, or a zero real part.

    See Also
    --------
    dualquat.dual_quaternion.normalize
    """
    return dqm.normalize(dq)


def dqisunit(dq: ArrayLike, tol: float = UNIT_TOL) -> NDArray[np.bool_]:
    """Whether dual quaternions are unit (toolbox: ``dqisunit(dq)``).

    Parameters
    ----------
    dq : array_like, shape (8,) or (N, 8)
        Dual quaternions.
    tol : float, optional
        Tolerance of both unit constraints, ``| |q|² - 1 | <= tol`` and
        ``|q . q'| <= tol * max(1, |q'|)``.  The MATLAB toolbox uses 1e-3 on its
        norm; the default here is the library's :data:`~dualquat._validation.UNIT_TOL`.

    Returns
    -------
    ndarray of bool, shape () or (N,)

    See Also
    --------
    dualquat.dual_quaternion.is_unit
    """
    return dqm.is_unit(dq, tol)


# -- MATLAB's rotations -------------------------------------------------------------------
def rotx(angle: ArrayLike) -> Array:
    """Rotation matrices about x by `angle` radians (MATLAB: ``rotx(angle)``).

    Parameters
    ----------
    angle : array_like, shape () or (N,)
        Angles in radians, as the seed uses them (``rotx(0.1)``).  MATLAB's own
        ``rotx`` takes degrees; Peter Corke's Robotics Toolbox's takes radians.

    Returns
    -------
    ndarray, shape (3, 3) or (N, 3, 3)
        ``[1 0 0; 0 cos -sin; 0 sin cos]``, an active rotation.
    """
    return quat.as_matrix(quat.from_axis_angle(_X_AXIS, angle))


def roty(angle: ArrayLike) -> Array:
    """Rotation matrices about y by `angle` radians (MATLAB: ``roty(angle)``).

    Parameters
    ----------
    angle : array_like, shape () or (N,)
        Angles in radians (see :func:`rotx`).

    Returns
    -------
    ndarray, shape (3, 3) or (N, 3, 3)
        ``[cos 0 sin; 0 1 0; -sin 0 cos]``.
    """
    return quat.as_matrix(quat.from_axis_angle(_Y_AXIS, angle))


def rotz(angle: ArrayLike) -> Array:
    """Rotation matrices about z by `angle` radians (MATLAB: ``rotz(angle)``).

    Parameters
    ----------
    angle : array_like, shape () or (N,)
        Angles in radians (see :func:`rotx`).

    Returns
    -------
    ndarray, shape (3, 3) or (N, 3, 3)
        ``[cos -sin 0; sin cos 0; 0 0 1]``.
    """
    return quat.as_matrix(quat.from_axis_angle(_Z_AXIS, angle))


def rotm2quat(R: ArrayLike, tol: float = UNIT_TOL) -> Array:
    """Unit quaternions ``(w, x, y, z)`` of rotation matrices (MATLAB: ``rotm2quat(R)``).

    Parameters
    ----------
    R : array_like, shape (3, 3) or (N, 3, 3)
        Rotation matrices (MATLAB's ``3-by-3-by-N`` is numpy's ``(N, 3, 3)``).
    tol : float, optional
        Tolerance of the rotation check.

    Returns
    -------
    ndarray, shape (4,) or (N, 4)
        Scalar first, with ``w >= 0``.

    Raises
    ------
    NotRotationError
        If a matrix is not a rotation within `tol`.

    See Also
    --------
    dualquat.quaternion.from_matrix
    """
    return quat.from_matrix(R, tol)


def rotm2axang(R: ArrayLike, tol: float = UNIT_TOL) -> Array:
    """Axis-angle rows ``[x, y, z, angle]`` of rotation matrices (MATLAB: ``rotm2axang(R)``).

    Parameters
    ----------
    R : array_like, shape (3, 3) or (N, 3, 3)
        Rotation matrices.
    tol : float, optional
        Tolerance of the rotation check.

    Returns
    -------
    ndarray, shape (4,) or (N, 4)
        The unit axis then the angle in radians, in ``[0, π]``; as MATLAB does,
        the identity gives ``[0, 0, 1, 0]``.

    See Also
    --------
    dualquat.quaternion.as_axis_angle
    """
    axis, angle = quat.as_axis_angle(quat.from_matrix(R, tol))
    return np.concatenate([axis, angle[..., np.newaxis]], axis=-1)


# -- the seed script's helpers ------------------------------------------------------------
myDualProd = dual_number.multiply
myDualSum = dual_number.add
myDualProdVect = dual_number.vector_scale
myDualSumVect = dual_number.add
myDualCrossVect = dual_number.vector_cross
myDualDotProd = dual_number.vector_dot
myDualScalarPart = dqm.scalar_part
myDualVectorPart = dqm.vector_part
myDualQuat = dqm.from_scalar_vector


# -- MATLAB's display ---------------------------------------------------------------------
def _short_number(x: float, integers: bool) -> str:
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "Inf" if x > 0 else "-Inf"
    if integers or x == 0:
        return str(int(x))
    return f"{x:.4f}"


def matlab_short(value: ArrayLike) -> str:
    """The rows of a scalar, vector or matrix as MATLAB's ``format short`` shows them.

    Parameters
    ----------
    value : array_like, shape (), (n,) or (m, n)
        Real numbers (or booleans).  A 1-D array is one row, as MATLAB's ``1-by-n``.

    Returns
    -------
    str
        One line per row, the entries separated by one space (the seed's text
        drops MATLAB's column padding).  If every finite entry is an integer,
        they print as integers (``-40 -96``); otherwise with four decimals, zero
        as ``0`` (``0 0 0 1.0000``).  When the largest magnitude is 1000 or
        more (or below 0.001), a matrix is printed in MATLAB's manner with a
        common power-of-ten factor line (``1.0e+03 *``) and a single number as
        ``1.2345e+03``.  Long rows are not wrapped into MATLAB's
        "Columns 1 through 7" blocks.

    Raises
    ------
    DualQuatError
        If `value` is not real or has more than two axes.

    Examples
    --------
    >>> print(matlab_short([[0.93629336, -0.28962948, -0.19866933, 100.0], [0, 0, 0, 1]]))
    0.9363 -0.2896 -0.1987 100.0000
    0 0 0 1.0000
    >>> print(matlab_short([-40, -96]))
    -40 -96
    """
    arr = as_float_array(value, "value")
    if arr.ndim > 2:
        raise DualQuatError(f"Expected `value` to have at most 2 axes (use disp for pages), got shape {arr.shape}.")
    if arr.size == 0:
        return "[]"
    rows = np.atleast_2d(arr).astype(np.float64)
    finite = rows[np.isfinite(rows)]
    integers = bool(np.all(finite == np.round(finite)))
    header = ""
    if not integers:
        largest = float(np.max(np.abs(finite)))
        if largest >= 1000 or 0 < largest < 0.001:
            if rows.size == 1:
                return f"{float(rows[0, 0]):.4e}"
            exponent = math.floor(math.log10(largest))
            header = f"1.0e{exponent:+03d} *\n"
            rows = rows / 10.0**exponent
    return header + "\n".join(" ".join(_short_number(float(x), integers) for x in row) for row in rows)


def disp(name: str, value: ArrayLike) -> None:
    """Print ``name =`` and then the value, as MATLAB shows an unterminated statement.

    ``disp("T", T)`` is what MATLAB prints for ``T = [R, t; 0 0 0 1]`` without a
    semicolon (and ``disp("ans", dq2tform(dqR))`` for a bare ``dq2tform(dqR)``);
    MATLAB's own ``disp(X)`` prints the value without the name.

    Parameters
    ----------
    name : str
        The variable name MATLAB would show.
    value : array_like, shape (), (n,), (m, n) or (N, m, n)
        A scalar, vector or matrix (see :func:`matlab_short`); a 3-D array
        prints as MATLAB's pages ``name(:,:,k) =``, page k being ``value[k - 1]``.

    Returns
    -------
    None
        A blank line follows each block.

    Examples
    --------
    >>> disp("dq3Scalar", [-40, -96])
    dq3Scalar =
    -40 -96
    <BLANKLINE>
    """
    arr = as_float_array(value, "value")
    if arr.ndim == 3:
        for k, page in enumerate(arr, start=1):
            print(f"{name}(:,:,{k}) =")
            print(matlab_short(page))
            print()
        return
    print(f"{name} =")
    print(matlab_short(arr))
    print()
