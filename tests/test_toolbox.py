"""Tests of dualquat.toolbox: the seed's MATLAB names over the library.

Every function is checked on a single (8,) / (4, 4) input and on an (N, ...) batch,
against the library function it wraps, against an independent NumPy oracle or scipy,
and against the numbers the seed prints.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.spatial.transform import Rotation

from dualquat import dual_number, toolbox
from dualquat import dual_quaternion as dqm
from dualquat import quaternion as quat
from dualquat.errors import DualQuatError, NotRotationError, NotUnitError, ShapeError, ZeroNormError
from dualquat.toolbox import (
    disp,
    dq2tform,
    dqconj,
    dqdisp,
    dqinv,
    dqisunit,
    dqmultiply,
    dqnorm,
    dqnormalize,
    matlab_short,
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

RTOL = 1e-12
N = 5

# -- the seed's values --------------------------------------------------------------------
DQ1 = np.array([1.0, 2, 3, 4, 5, 6, 7, 8])
DQ2 = np.array([2.0, 1, 4, 7, 1, 2, 3, 1])
DQ3 = np.array([-40.0, 10, 0, 20, -96, 29, 12, 73])  # (-40 + 10i + 0j + 20k) + ε(-96 + 29i + 12j + 73k)
T_SEED_SHORT = np.array(  # T = [R, t; 0 0 0 1] as the seed prints it (format short)
    [
        [0.9363, -0.2896, -0.1987, 100.0],
        [0.2751, 0.9564, -0.0978, 200.0],
        [0.2184, 0.0370, 0.9752, 300.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
)
DQR_SEED_SHORT = np.array([0.9833, 0.0343, -0.1060, 0.1436, -12.6473, 79.4277, 96.2968, 138.7740])
T_VEC = np.array([100.0, 200.0, 300.0])


def seed_R() -> np.ndarray:
    return rotx(0.1) @ roty(-0.2) @ rotz(0.3)


def seed_T() -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = seed_R()
    T[:3, 3] = T_VEC
    return T


# -- independent oracles ------------------------------------------------------------------
def oracle_qmul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product written out as in the seed: (p0 q0 - p.q, p0 q + q0 p + p x q)."""
    p0, pv = p[..., :1], p[..., 1:]
    q0, qv = q[..., :1], q[..., 1:]
    w = p0 * q0 - np.sum(pv * qv, axis=-1, keepdims=True)
    return np.concatenate([w, p0 * qv + q0 * pv + np.cross(pv, qv)], axis=-1)


def oracle_dqmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(A + εB)(C + εD) = AC + ε(AD + BC)."""
    A, B, C, D = a[..., :4], a[..., 4:], b[..., :4], b[..., 4:]
    return np.concatenate([oracle_qmul(A, C), oracle_qmul(A, D) + oracle_qmul(B, C)], axis=-1)


def random_transforms(rng: np.random.Generator, n: int) -> np.ndarray:
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = Rotation.random(n, rng=rng).as_matrix()
    T[:, :3, 3] = rng.uniform(-500, 500, size=(n, 3))
    return T


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20240611)


# -- __all__ and docstrings ---------------------------------------------------------------
def test_all_names_exist_and_docstrings_name_matlab() -> None:
    for name in toolbox.__all__:
        obj = getattr(toolbox, name)
        assert callable(obj), name
    for name in ["dqmultiply", "dqconj", "dqdisp", "tform2dq", "dq2tform", "dqnorm", "dqinv", "dqnormalize"]:
        assert f"toolbox: ``{name}(" in (getattr(toolbox, name).__doc__ or ""), name
    assert "toolbox: ``dqisunit(dq)``" in (dqisunit.__doc__ or "")
    for name in ["rotx", "roty", "rotz", "rotm2quat", "rotm2axang"]:
        assert f"MATLAB: ``{name}(" in (getattr(toolbox, name).__doc__ or ""), name


def test_seed_helpers_are_the_library_functions() -> None:
    assert myDualProd is dual_number.multiply
    assert myDualSum is dual_number.add
    assert myDualProdVect is dual_number.vector_scale
    assert myDualSumVect is dual_number.add
    assert myDualCrossVect is dual_number.vector_cross
    assert myDualDotProd is dual_number.vector_dot
    assert myDualScalarPart is dqm.scalar_part
    assert myDualVectorPart is dqm.vector_part
    assert myDualQuat is dqm.from_scalar_vector


# -- dqmultiply ---------------------------------------------------------------------------
def test_dqmultiply_seed() -> None:
    # dq3 = dqmultiply(dq1, dq2) -> (-40 + 10i + 0j + 20k) + ε(-96 + 29i + 12j + 73k)
    assert_array_equal(dqmultiply(DQ1, DQ2), DQ3)
    assert_array_equal(dqmultiply([1, 2, 3, 4, 5, 6, 7, 8], [2, 1, 4, 7, 1, 2, 3, 1]), DQ3)
    assert dqmultiply(DQ1, DQ2).shape == (8,)


def test_dqmultiply_batch(rng: np.random.Generator) -> None:
    a = rng.normal(size=(N, 8))
    b = rng.normal(size=(N, 8))
    got = dqmultiply(a, b)
    assert got.shape == (N, 8)
    assert_allclose(got, oracle_dqmul(a, b), rtol=RTOL, atol=1e-14)
    assert_array_equal(got, dqm.multiply(a, b))
    # one (8,) against a batch broadcasts, as a 1-by-8 row against N rows
    assert_allclose(dqmultiply(DQ1, b), oracle_dqmul(np.broadcast_to(DQ1, (N, 8)), b), rtol=RTOL)
    assert_array_equal(dqmultiply(np.stack([DQ1, DQ2]), np.stack([DQ2, DQ1])), [DQ3, dqm.multiply(DQ2, DQ1)])


def test_dqmultiply_composes_like_matrices(rng: np.random.Generator) -> None:
    T1, T2 = random_transforms(rng, N), random_transforms(rng, N)
    assert_allclose(dq2tform(dqmultiply(tform2dq(T1), tform2dq(T2))), T1 @ T2, rtol=1e-10, atol=1e-9)


def test_dqmultiply_shape_error_is_the_librarys() -> None:
    with pytest.raises(ShapeError, match=re.escape("Expected `a` to have shape (..., 8), got (3,).")):
        dqmultiply([1, 2, 3], DQ1)


# -- dqconj -------------------------------------------------------------------------------
def test_dqconj_seed() -> None:
    # dqdisp(dqconj(dq1)): 1, -2, -3, -4, 5, -6, -7, -8
    assert_array_equal(dqconj(DQ1), [1, -2, -3, -4, 5, -6, -7, -8])


def test_dqconj_batch_and_kinds(rng: np.random.Generator) -> None:
    x = rng.normal(size=(N, 8))
    got = dqconj(x)
    assert got.shape == (N, 8)
    assert_array_equal(got, x * [1, -1, -1, -1, 1, -1, -1, -1])
    assert_array_equal(got, dqm.conjugate(x))
    assert_array_equal(dqconj(x, "dual"), x * [1, 1, 1, 1, -1, -1, -1, -1])
    assert_array_equal(dqconj(x, "both"), x * [1, -1, -1, -1, -1, 1, 1, 1])


# -- dqdisp -------------------------------------------------------------------------------
def test_dqdisp_seed_lines(capsys: pytest.CaptureFixture[str]) -> None:
    assert dqdisp(DQ1) is None
    dqdisp([2, 1, 4, 7, 1, 2, 3, 1])
    dqdisp(dqmultiply(DQ1, DQ2))
    # The seed typesets dqconj(dq1) as "(1 - 2i - 3j - 4k) + ε(5 - 6i - 7j - 8k)", but
    # the toolbox's dqdisp prints "+ -" before a negative component (the seed's own
    # "+ -0.10602j" and "+ -207.3512k"); the library prints "+ -" consistently, so the
    # conjugate's numbers 1, -2, -3, -4, 5, -6, -7, -8 appear in that format.
    dqdisp(dqconj(DQ1))
    assert capsys.readouterr().out.splitlines() == [
        "(1 + 2i + 3j + 4k) + ε(5 + 6i + 7j + 8k)",
        "(2 + 1i + 4j + 7k) + ε(1 + 2i + 3j + 1k)",
        "(-40 + 10i + 0j + 20k) + ε(-96 + 29i + 12j + 73k)",
        "(1 + -2i + -3j + -4k) + ε(5 + -6i + -7j + -8k)",
    ]


def test_dqdisp_screw_line(capsys: pytest.CaptureFixture[str]) -> None:
    dqdisp(tform2dq(seed_T()))
    assert capsys.readouterr().out == (
        "(0.98335 + 0.034271i + -0.10602j + 0.14357k) + ε(-12.6473 + 79.4277i + 96.2968j + 138.774k)\n"
    )


def test_dqdisp_batch_one_line_per_row(capsys: pytest.CaptureFixture[str]) -> None:
    batch = np.stack([DQ1, DQ2, DQ3])
    assert dqdisp(batch) is None
    out = capsys.readouterr().out
    assert out.splitlines() == [
        "(1 + 2i + 3j + 4k) + ε(5 + 6i + 7j + 8k)",
        "(2 + 1i + 4j + 7k) + ε(1 + 2i + 3j + 1k)",
        "(-40 + 10i + 0j + 20k) + ε(-96 + 29i + 12j + 73k)",
    ]
    assert out == str(dqm.DualQuaternion(batch)) + "\n"


# -- tform2dq / dq2tform ------------------------------------------------------------------
def test_tform2dq_seed() -> None:
    T = seed_T()
    qR = rotm2quat(T[:3, :3])
    t = T_VEC
    # dqR = [qR, 1/2 * [-qR(2:4) * t, qR(1) * t' + cross(t', qR(2:4)')]]
    want = np.concatenate([qR, 0.5 * np.concatenate([[-qR[1:4] @ t], qR[0] * t + np.cross(t, qR[1:4])])])
    got = tform2dq(T)
    assert got.shape == (8,)
    assert_allclose(got, want, rtol=RTOL, atol=1e-12)
    assert_allclose(got, DQR_SEED_SHORT, atol=5e-5)  # the seed's dqR1, to its four decimals
    assert_array_equal(got, dqm.from_matrix(T))


def test_dq2tform_seed() -> None:
    dqR = tform2dq(seed_T())
    assert_allclose(dq2tform(dqR), seed_T(), rtol=1e-12, atol=1e-12)
    assert_allclose(dq2tform(dqR), T_SEED_SHORT, atol=5e-5)
    # dq2tform(dqR) and dq2tform(-dqR) are the same transform
    assert_allclose(dq2tform(-dqR), dq2tform(dqR), rtol=0, atol=1e-12)
    assert_array_equal(dq2tform(dqR), dqm.as_matrix(dqR))


def test_tform2dq_dq2tform_batch(rng: np.random.Generator) -> None:
    T = random_transforms(rng, N)
    dq = tform2dq(T)
    assert dq.shape == (N, 8)
    assert np.all(dq[:, 0] >= 0)
    for k in range(N):
        assert_array_equal(dq[k], tform2dq(T[k]))
    # the dual part is ½ (0, t) q, written with the independent product
    pure_t = np.concatenate([np.zeros((N, 1)), T[:, :3, 3]], axis=-1)
    assert_allclose(dq[:, 4:], 0.5 * oracle_qmul(pure_t, dq[:, :4]), rtol=1e-12, atol=1e-10)
    back = dq2tform(dq)
    assert back.shape == (N, 4, 4)
    assert_allclose(back, T, rtol=1e-12, atol=1e-10)
    assert_allclose(dq2tform(-dq), T, rtol=1e-12, atol=1e-10)


def test_tform2dq_dq2tform_errors() -> None:
    with pytest.raises(NotRotationError, match="is not a rigid transform"):
        tform2dq(np.diag([1.0, 1.0, 2.0, 1.0]))
    with pytest.raises(NotUnitError, match="is not a unit dual quaternion"):
        dq2tform(DQ1)


# -- dqnorm, dqinv, dqnormalize, dqisunit -------------------------------------------------
def test_dqnorm() -> None:
    # |q| = sqrt(30), q . q' = 5 + 12 + 21 + 32 = 70 -> sqrt(30) + ε 70 / sqrt(30)
    assert_allclose(dqnorm(DQ1), [np.sqrt(30), 70 / np.sqrt(30)], rtol=RTOL)
    assert_allclose(dqnorm(tform2dq(seed_T())), [1.0, 0.0], rtol=RTOL, atol=1e-12)
    batch = np.stack([DQ1, DQ2, DQ3])
    got = dqnorm(batch)
    assert got.shape == (3, 2)
    assert_array_equal(got, dqm.norm(batch))
    # (|q| + ε n')² = dq * dqconj(dq), whose real part is (|q|², 0, 0, 0) and dual part (2 q.q', 0, 0, 0)
    sq = dqmultiply(batch, dqconj(batch))
    assert_allclose(got[:, 0] ** 2, sq[:, 0], rtol=RTOL)
    assert_allclose(2 * got[:, 0] * got[:, 1], sq[:, 4], rtol=RTOL)
    with pytest.raises(ZeroNormError):
        dqnorm([0, 0, 0, 0, 1, 2, 3, 4])


def test_dqinv(rng: np.random.Generator) -> None:
    identity = np.array([1.0, 0, 0, 0, 0, 0, 0, 0])
    assert_allclose(dqmultiply(DQ1, dqinv(DQ1)), identity, atol=1e-14)
    assert_allclose(dqmultiply(dqinv(DQ1), DQ1), identity, atol=1e-14)
    batch = rng.normal(size=(N, 8))
    inv = dqinv(batch)
    assert inv.shape == (N, 8)
    assert_array_equal(inv, dqm.inverse(batch))
    assert_allclose(dqmultiply(batch, inv), np.broadcast_to(identity, (N, 8)), atol=1e-12)
    # for unit dual quaternions the inverse is the conjugate, and the matrix inverse
    T = random_transforms(rng, N)
    dq = tform2dq(T)
    assert_allclose(dqinv(dq), dqconj(dq), rtol=1e-12, atol=1e-12)
    assert_allclose(dq2tform(dqinv(dq)), np.linalg.inv(T), rtol=1e-10, atol=1e-9)


def test_dqnormalize_and_dqisunit(rng: np.random.Generator) -> None:
    assert not dqisunit(DQ1)
    unit = dqnormalize(DQ1)
    assert unit.shape == (8,)
    assert dqisunit(unit)
    assert_allclose(dqnorm(unit), [1.0, 0.0], atol=1e-14)
    assert_array_equal(unit, dqm.normalize(DQ1))
    # dividing by the dual norm: unit * (|q| + ε n') = dq
    n = dqnorm(DQ1)
    assert_allclose(dqm.scale_dual(unit, n), DQ1, rtol=1e-12)

    batch = rng.normal(size=(N, 8))
    assert_array_equal(dqisunit(batch), np.zeros(N, dtype=bool))
    unit = dqnormalize(batch)
    assert unit.shape == (N, 8)
    flags = dqisunit(unit)
    assert flags.shape == (N,)
    assert flags.all()
    assert_array_equal(dqisunit(tform2dq(random_transforms(rng, N))), np.ones(N, dtype=bool))
    assert dqisunit(tform2dq(seed_T())).shape == ()
    # the tolerance is passed through
    almost = tform2dq(seed_T()) * (1 + 1e-4)
    assert not dqisunit(almost)
    assert dqisunit(almost, tol=1e-3)


# -- rotx, roty, rotz ---------------------------------------------------------------------
def explicit_rotations(a: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    c, s = np.cos(a), np.sin(a)
    return (
        np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
        np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
        np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]),
    )


@pytest.mark.parametrize("a", [0.0, 0.1, -0.2, 0.3, 1.2, np.pi / 2, np.pi, -2.5])
def test_rotxyz_explicit(a: float) -> None:
    Rx, Ry, Rz = explicit_rotations(a)
    assert_allclose(rotx(a), Rx, rtol=0, atol=1e-15)
    assert_allclose(roty(a), Ry, rtol=0, atol=1e-15)
    assert_allclose(rotz(a), Rz, rtol=0, atol=1e-15)


def test_rotxyz_batch() -> None:
    angles = np.array([0.1, -0.2, 0.3, 1.2])
    for fn, k in [(rotx, 0), (roty, 1), (rotz, 2)]:
        got = fn(angles)
        assert got.shape == (4, 3, 3)
        for i, a in enumerate(angles):
            assert_allclose(got[i], explicit_rotations(a)[k], rtol=0, atol=1e-15)


def test_rotxyz_are_radians_seed_T() -> None:
    # The seed's T(1,1) = 0.9363 for rotx(0.1) * roty(-0.2) * rotz(0.3): radians, not degrees.
    R = seed_R()
    assert f"{R[0, 0]:.4f}" == "0.9363"
    assert_allclose(R, T_SEED_SHORT[:3, :3], atol=5e-5)
    # intrinsic x-y-z Euler angles: R = Rx Ry Rz
    assert_allclose(R, Rotation.from_euler("XYZ", [0.1, -0.2, 0.3]).as_matrix(), rtol=0, atol=1e-15)


# -- rotm2quat, rotm2axang ----------------------------------------------------------------
def test_rotm2quat_against_scipy(rng: np.random.Generator) -> None:
    rot = Rotation.random(N, rng=rng)
    got = rotm2quat(rot.as_matrix())
    assert got.shape == (N, 4)
    want = rot.as_quat(scalar_first=True)
    want = np.where(want[:, :1] < 0, -want, want)  # w >= 0, the same rotation
    assert_allclose(got, want, rtol=0, atol=1e-14)
    assert_array_equal(got, quat.from_matrix(rot.as_matrix()))
    one = rotm2quat(seed_R())
    assert one.shape == (4,)
    assert_allclose(one, Rotation.from_matrix(seed_R()).as_quat(scalar_first=True), atol=1e-15)
    assert_allclose(one, DQR_SEED_SHORT[:4], atol=5e-5)  # qR, the real part of the seed's dqR


def test_rotm2axang_against_scipy(rng: np.random.Generator) -> None:
    rot = Rotation.random(N, rng=rng)
    got = rotm2axang(rot.as_matrix())
    assert got.shape == (N, 4)
    rotvec = rot.as_rotvec()
    angle = np.linalg.norm(rotvec, axis=-1)
    assert_allclose(got[:, 3], angle, rtol=1e-12)
    assert_allclose(got[:, :3], rotvec / angle[:, None], rtol=0, atol=1e-12)
    assert_allclose(np.linalg.norm(got[:, :3], axis=-1), 1.0, rtol=1e-14)
    one = rotm2axang(seed_R())
    assert one.shape == (4,)
    rv = Rotation.from_matrix(seed_R()).as_rotvec()
    assert_allclose(one, [*(rv / np.linalg.norm(rv)), np.linalg.norm(rv)], rtol=1e-12)
    # as MATLAB's rotm2axang: the identity is [0 0 1 0]
    assert_array_equal(rotm2axang(np.eye(3)), [0.0, 0.0, 1.0, 0.0])
    with pytest.raises(NotRotationError):
        rotm2axang(np.diag([1.0, 1.0, -1.0]))


# -- the seed script's helpers ------------------------------------------------------------
def test_seed_helpers_seed_values() -> None:
    s1, qv1 = myDualScalarPart(DQ1), myDualVectorPart(DQ1)
    s2, qv2 = myDualScalarPart(DQ2), myDualVectorPart(DQ2)
    # sd = [qd(1), qd(5)];  vd = [qd(2:4)', qd(6:end)'];
    assert_array_equal(s1, [1, 5])
    assert_array_equal(qv1, [[2, 6], [3, 7], [4, 8]])
    assert_array_equal(s2, [2, 1])
    assert_array_equal(qv2, [[1, 2], [4, 3], [7, 1]])
    # d = [d1(1) * d2(1), d1(1) * d2(2) + d2(1) * d1(2)]
    assert_array_equal(myDualProd(s1, s2), [2, 11])
    # dv(1, 1) = dv1(:, 1)' * dv2(:, 1); dv(1, 2) = dv1(:, 1)' * dv2(:, 2) + dv1(:, 2)' * dv2(:, 1)
    assert_array_equal(myDualDotProd(qv1, qv2), [qv1[:, 0] @ qv2[:, 0], qv1[:, 0] @ qv2[:, 1] + qv1[:, 1] @ qv2[:, 0]])
    dq3Scalar = myDualSum(myDualProd(s1, s2), -myDualDotProd(qv1, qv2))
    assert_array_equal(dq3Scalar, [-40, -96])
    # the seed's loop: dv(i, :) = myDualProd(s1, dv1(i, :))
    assert_array_equal(myDualProdVect(s1, qv2), [myDualProd(s1, row) for row in qv2])
    # the seed's myDualCrossVect, row by row
    x, y, z = qv1
    p, q, r = qv2
    assert_array_equal(
        myDualCrossVect(qv1, qv2),
        [
            myDualSumVect(myDualProd(y, r), -myDualProd(z, q)),
            myDualSumVect(myDualProd(z, p), -myDualProd(x, r)),
            myDualSumVect(myDualProd(x, q), -myDualProd(y, p)),
        ],
    )
    dq3Vect = myDualSumVect(myDualSumVect(myDualProdVect(s1, qv2), myDualProdVect(s2, qv1)), myDualCrossVect(qv1, qv2))
    assert dq3Vect.shape == (3, 2)
    assert_array_equal(dq3Vect, [[10, 29], [0, 12], [20, 73]])
    dq31 = myDualQuat(dq3Scalar, dq3Vect)
    assert dq31.shape == (8,)
    assert_array_equal(dq31, DQ3)
    assert_array_equal(dq31, dqmultiply(DQ1, DQ2))


def test_seed_helpers_batch(rng: np.random.Generator) -> None:
    a = rng.normal(size=(N, 8))
    b = rng.normal(size=(N, 8))
    s1, qv1 = myDualScalarPart(a), myDualVectorPart(a)
    s2, qv2 = myDualScalarPart(b), myDualVectorPart(b)
    assert s1.shape == (N, 2)
    assert qv1.shape == (N, 3, 2)
    scalar = myDualSum(myDualProd(s1, s2), -myDualDotProd(qv1, qv2))
    vect = myDualSumVect(myDualSumVect(myDualProdVect(s1, qv2), myDualProdVect(s2, qv1)), myDualCrossVect(qv1, qv2))
    assert scalar.shape == (N, 2)
    assert vect.shape == (N, 3, 2)
    got = myDualQuat(scalar, vect)
    assert got.shape == (N, 8)
    assert_allclose(got, dqmultiply(a, b), rtol=1e-12, atol=1e-14)
    assert_allclose(got, oracle_dqmul(a, b), rtol=1e-12, atol=1e-14)


# -- matlab_short and disp ----------------------------------------------------------------
def test_matlab_short_seed_rows() -> None:
    assert matlab_short(seed_T()).splitlines() == [
        "0.9363 -0.2896 -0.1987 100.0000",
        "0.2751 0.9564 -0.0978 200.0000",
        "0.2184 0.0370 0.9752 300.0000",
        "0 0 0 1.0000",
    ]
    assert matlab_short(tform2dq(seed_T())) == "0.9833 0.0343 -0.1060 0.1436 -12.6473 79.4277 96.2968 138.7740"
    assert matlab_short([-40.0, -96.0]) == "-40 -96"
    assert matlab_short([[10, 29], [0, 12], [20, 73]]) == "10 29\n0 12\n20 73"


def test_matlab_short_other_cases() -> None:
    assert matlab_short(3) == "3"
    assert matlab_short(0.5) == "0.5000"
    assert matlab_short(-1e-6) == "-1.0000e-06"
    assert matlab_short(1234.5) == "1.2345e+03"
    assert matlab_short([0.5, 1234.5]) == "1.0e+03 *\n0.0005 1.2345"
    assert matlab_short([True, False]) == "1 0"
    assert matlab_short([np.nan, 1.5, -np.inf]) == "NaN 1.5000 -Inf"
    assert matlab_short([[np.inf, 2.0]]) == "Inf 2"
    assert matlab_short([]) == "[]"
    assert matlab_short([-0.0, 0.25]) == "0 0.2500"
    with pytest.raises(DualQuatError, match="at most 2 axes"):
        matlab_short(np.zeros((2, 4, 4)))


def test_disp(capsys: pytest.CaptureFixture[str]) -> None:
    assert disp("dq3Scalar", [-40, -96]) is None
    disp("T", seed_T())
    assert capsys.readouterr().out == (
        "dq3Scalar =\n-40 -96\n\n"
        "T =\n"
        "0.9363 -0.2896 -0.1987 100.0000\n"
        "0.2751 0.9564 -0.0978 200.0000\n"
        "0.2184 0.0370 0.9752 300.0000\n"
        "0 0 0 1.0000\n\n"
    )


def test_disp_pages(capsys: pytest.CaptureFixture[str]) -> None:
    disp("R", rotz(np.array([0.0, np.pi / 2])))
    # page 2 is rotz(pi/2), whose cos(pi/2) = 6e-17 prints as MATLAB shows it, 0.0000
    assert capsys.readouterr().out.splitlines() == [
        "R(:,:,1) =",
        "1 0 0",
        "0 1 0",
        "0 0 1",
        "",
        "R(:,:,2) =",
        "0.0000 -1.0000 0",
        "1.0000 0.0000 0",
        "0 0 1.0000",
        "",
    ]
