"""The seed document's MATLAB script, run in Python with :mod:`dualquat.toolbox`.

Each block below is one block of the seed's MATLAB code, in the seed's order, with
the MATLAB line it stands for in a comment; it prints what the seed shows:

1. dual-quaternion algebra: ``dqdisp`` of dq1, its conjugate, dq2 and dq1 * dq2,
   then the same product from the dual-number helpers (``dq3Scalar =``,
   ``dq3Vect =``);
2. unit dual quaternions and rigid transforms: ``T =``, ``dqR =``, ``dqR1 =``, ``ans =``;
3. the screw-theory example (theta, axis, d, c, m computed step by step as the
   seed's script does; the library's one-call route,
   ``DualQuaternion.from_screw(*DualQuaternion.from_matrix(T).as_screw()[:4])``,
   gives the same line and is tested in ``tests/test_screw.py``);
4. hand-eye: ``dqA * dqR`` and ``dqR * dqB`` agree, and ``dqR`` and ``-dqR`` are the
   same transform.

MATLAB differences: vectors are 1-D numpy arrays (``t`` is the seed's column
``[100; 200; 300]``), ``*`` of matrices is ``@``, indices start at 0
(``qR(2:4)`` is ``qR[1:4]``), and a statement without a semicolon, which MATLAB
echoes, is written ``disp("name", value)``.

Run it as ``python examples/seed_walkthrough.py``.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy import cos, cross, sin
from numpy.linalg import inv

from dualquat.toolbox import (
    disp,
    dq2tform,
    dqconj,
    dqdisp,
    dqmultiply,
    myDualCrossVect,
    myDualDotProd,
    myDualProd,
    myDualProdVect,
    myDualQuat,
    myDualScalarPart,
    myDualSum,
    myDualSumVect,
    myDualVectorPart,
    rotm2axang,
    rotm2quat,
    rotx,
    roty,
    rotz,
    tform2dq,
)

Array = np.ndarray[Any, np.dtype[np.float64]]


def cot(x: Any) -> Any:
    """MATLAB's ``cot``."""
    return 1.0 / np.tan(x)


def homogeneous(R: Any, t: Any) -> Array:
    """MATLAB's ``[R, t; 0 0 0 1]`` for a 3 x 3 R and a translation t."""
    return np.block([[np.asarray(R, dtype=float), np.reshape(t, (3, 1))], [np.array([[0.0, 0.0, 0.0, 1.0]])]])


def dual_quaternion_algebra() -> None:
    """Seed: "Using this package, we define two dual quaternions"."""
    print("%% Dual quaternions")
    # clear all; clc; close all;   (nothing to clear in a fresh Python process)

    # dq1 = [1 2 3 4 5 6 7 8];
    # dqdisp(dq1);
    # dqdisp(dqconj(dq1));
    dq1 = np.array([1, 2, 3, 4, 5, 6, 7, 8], dtype=float)
    dqdisp(dq1)
    dqdisp(dqconj(dq1))  # the seed typesets this line "(1 - 2i ...)"; dqdisp prints "+ -2i" (see the tests)

    # dq2 = [2 1 4 7 1 2 3 1];
    # dqdisp(dq2);
    dq2 = np.array([2, 1, 4, 7, 1, 2, 3, 1], dtype=float)
    dqdisp(dq2)

    # dq3 = dqmultiply(dq1, dq2);
    # dqdisp(dq3);
    dq3 = dqmultiply(dq1, dq2)
    dqdisp(dq3)

    # % scalar part = s1 * s2 - qv1' * qv2
    # % vector part = s1 * qv2 + s2 * qv1 + cross(qv1, qv2)
    s1 = myDualScalarPart(dq1)  # s1 = myDualScalarPart(dq1);
    qv1 = myDualVectorPart(dq1)  # qv1 = myDualVectorPart(dq1);
    s2 = myDualScalarPart(dq2)  # s2 = myDualScalarPart(dq2);
    qv2 = myDualVectorPart(dq2)  # qv2 = myDualVectorPart(dq2);

    # dq3Scalar = myDualSum(myDualProd(s1, s2), -myDualDotProd(qv1, qv2))
    dq3Scalar = myDualSum(myDualProd(s1, s2), -myDualDotProd(qv1, qv2))
    disp("dq3Scalar", dq3Scalar)

    # dq3Vect = myDualSumVect(myDualSumVect(myDualProdVect(s1, qv2), ...
    #     myDualProdVect(s2, qv1)), ...
    #     myDualCrossVect(qv1, qv2))
    dq3Vect = myDualSumVect(
        myDualSumVect(myDualProdVect(s1, qv2), myDualProdVect(s2, qv1)),
        myDualCrossVect(qv1, qv2),
    )
    disp("dq3Vect", dq3Vect)

    # dq31 = myDualQuat(dq3Scalar, dq3Vect);
    # dqdisp(dq31);
    dq31 = myDualQuat(dq3Scalar, dq3Vect)
    dqdisp(dq31)
    print()


def rigid_transform() -> tuple[Array, Array, Array, Array]:
    """Seed: "Let's do an example with the Dual quaternion ToolBox"; returns R, t, T, dqR."""
    print("%% Unit dual quaternions and spatial rotations and translations")
    # % Define a Rotation
    # R = rotx(0.1) * roty(-0.2) * rotz(0.3);
    # qR = rotm2quat(R);
    # t = [100; 200; 300];
    R = rotx(0.1) @ roty(-0.2) @ rotz(0.3)
    qR = rotm2quat(R)
    t = np.array([100.0, 200.0, 300.0])

    # T = [R, t; 0 0 0 1]
    T = homogeneous(R, t)
    disp("T", T)

    # dqR = [qR, 1/2 * [-qR(2:4) * t, qR(1) * t' + cross(t', qR(2:4)')]]
    dqR = np.concatenate([qR, 1 / 2 * np.concatenate([[-qR[1:4] @ t], qR[0] * t + cross(t, qR[1:4])])])
    disp("dqR", dqR)

    # dqR1 = tform2dq(T) % Extract dq from T using the toolbox
    dqR1 = tform2dq(T)
    disp("dqR1", dqR1)

    # dq2tform(dqR) % Get T from dq using toolbox
    disp("ans", dq2tform(dqR))
    return R, t, T, dqR


def screw_theory(R: Array, t: Array, dqR: Array) -> None:
    """Seed: "Example in Matlab for the previous T = [R, t; 0 0 0 1] value"."""
    print("%% Relationship between dual quaternions and screw theory")
    # % Get the axis-angle of R
    # axAng = rotm2axang(R);
    # theta = axAng(4);
    # axis = axAng(1:3)';
    axAng = rotm2axang(R)
    theta = axAng[3]
    axis = axAng[0:3]

    # d = axis' * t;
    # c = 1/2 * (t - d * axis + cot(theta / 2) * cross(axis, t));
    # m = cross(c, axis);
    d = axis @ t
    c = 1 / 2 * (t - d * axis + cot(theta / 2) * cross(axis, t))
    m = cross(c, axis)

    # dqrealQuadRT = [cos(theta / 2), -d/2 * sin(theta / 2)];
    # dqvectQuadRT = myDualProdVect([sin(theta / 2), +d/2 * cos(theta / 2)], ...
    #                                [axis, m]);
    # dqdisp(myDualQuat(dqrealQuadRT, dqvectQuadRT))
    dqrealQuadRT = np.array([cos(theta / 2), -d / 2 * sin(theta / 2)])
    dqvectQuadRT = myDualProdVect([sin(theta / 2), +d / 2 * cos(theta / 2)], np.column_stack([axis, m]))
    dqdisp(myDualQuat(dqrealQuadRT, dqvectQuadRT))
    print()

    # "We can realize that we get exactly the previous value!!!"  (the seed shows dqR again)
    disp("dqR", dqR)


def hand_eye(T: Array, dqR: Array) -> None:
    """Seed: "Hand-Eye estimation with Dual Quaternions", "Let's do one example in Matlab"."""
    print("%% Hand-Eye estimation with Dual Quaternions")
    # % Give Tx, TA
    # TX = T;
    # RA = rotx(0.5) * roty(1.2) * rotz(0.1);
    # TA = [RA, [-200; 300; -500]; 0 0 0 1];
    # TB = inv(TX) * TA * TX;
    TX = T
    RA = rotx(0.5) @ roty(1.2) @ rotz(0.1)
    TA = homogeneous(RA, [-200.0, 300.0, -500.0])
    TB = inv(TX) @ TA @ TX

    # dqA = tform2dq(TA);
    # dqB = tform2dq(TB);
    dqA = tform2dq(TA)
    dqB = tform2dq(TB)

    # dqdisp(dqmultiply(dqA, dqR))
    # dqdisp(dqmultiply(dqR, dqB))
    dqdisp(dqmultiply(dqA, dqR))
    dqdisp(dqmultiply(dqR, dqB))
    print()

    # % Give the transform from dqR and -dqR
    # dq2tform(dqR)
    # dq2tform(- dqR)
    disp("ans", dq2tform(dqR))
    disp("ans", dq2tform(-dqR))


def main(argv: Sequence[str] | None = None) -> int:
    """Run the seed's script section by section; return the exit status 0."""
    del argv  # no options
    dual_quaternion_algebra()
    R, t, T, dqR = rigid_transform()
    screw_theory(R, t, dqR)
    hand_eye(T, dqR)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
