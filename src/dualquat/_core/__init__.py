"""Compiled kernels (numpy generalized ufuncs over float32 and float64).

The ``he_*`` ufuncs (float64 only) are the per-pose kernels of the hand-eye
maximum-likelihood refinement (:mod:`dualquat.handeye.model`).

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
    he_noise_nll,
    he_residual_eih,
    he_residual_eth,
    he_residual_only_eih,
    he_residual_only_eth,
    he_whiten,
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
    "he_noise_nll",
    "he_residual_eih",
    "he_residual_eth",
    "he_residual_only_eih",
    "he_residual_only_eth",
    "he_whiten",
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
