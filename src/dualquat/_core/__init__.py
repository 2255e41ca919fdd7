"""Compiled kernels (numpy generalized ufuncs over float32 and float64).

Internal: the public functions in :mod:`dualquat.quaternion` and
:mod:`dualquat.dual_quaternion` validate their arguments and then call these.
"""

from ._kernels import (
    dqconj,
    dqfromrt,
    dqmul,
    dqnormalize,
    dqtomat,
    dqtrans,
    dqtransform,
    dqunitdefect,
    mattodq,
    mattoq,
    qconj,
    qmul,
    qrotate,
    qtomat,
    qunitdefect,
    rigiddefect,
    rotdefect,
)

__all__ = [
    "dqconj",
    "dqfromrt",
    "dqmul",
    "dqnormalize",
    "dqtomat",
    "dqtrans",
    "dqtransform",
    "dqunitdefect",
    "mattodq",
    "mattoq",
    "qconj",
    "qmul",
    "qrotate",
    "qtomat",
    "qunitdefect",
    "rigiddefect",
    "rotdefect",
]
