"""Compiled kernels (numpy generalized ufuncs over float32 and float64).

Internal: the public functions in :mod:`dualquat.quaternion` and
:mod:`dualquat.dual_quaternion` validate their arguments and then call these.
"""

from ._kernels import (
    dqconj,
    dqexp,
    dqfromrt,
    dqline,
    dqlog,
    dqmul,
    dqnormalize,
    dqpow,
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
    sclerp,
)

__all__ = [
    "dqconj",
    "dqexp",
    "dqfromrt",
    "dqline",
    "dqlog",
    "dqmul",
    "dqnormalize",
    "dqpow",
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
    "sclerp",
]
