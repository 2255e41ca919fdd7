"""The compiled kernels of the hand-eye refinement and the pieces built on them.

- ``_core.he_residual_*``: against the finite-difference and truth checks of
  ``pose_residuals`` in test_handeye_auto.py (which now run on these kernels), plus
  broadcasting over hypotheses, strides and out=;
- ``_core.he_whiten`` and ``_core.he_noise_nll``: against numpy's Cholesky, slogdet
  and inverse, and against finite differences of their own values;
- ``refine._newton_minimize``: on functions with known minima, inside and on the box;
- ``robust._minimal_hypotheses`` (Daniilidis on many minimal sets at once): exact on
  noise-free data, unusable when degenerate, the same X as the one-set solver;
- ``_threads.single_threaded_blas``: one BLAS thread inside, the old count after.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from numpy.testing import assert_allclose
from threadpoolctl import threadpool_info

from dualquat import _core
from dualquat._rigid import invert_rigid
from dualquat._threads import single_threaded_blas
from dualquat.handeye import simulate
from dualquat.handeye.closed_form.daniilidis import solve_daniilidis
from dualquat.handeye.model import pose_residuals
from dualquat.handeye.model import whiten as _whiten
from dualquat.handeye.model.noise import _restricted_term
from dualquat.handeye.model.noise import newton_minimize as _newton_minimize
from dualquat.handeye.pairs import select_pairs
from dualquat.handeye.pipeline.robust_start import _minimal_hypotheses
from dualquat.handeye.setups import motions
from dualquat.handeye.simulation import SimulatedPoses

Array = np.ndarray
SETUPS = ["eye-in-hand", "eye-to-hand"]
VAR = np.array([0.02**2, 0.05**2, 0.01**2])  # (σ_rc², σ_t², σ_rg²)


def noisy_scene(setup: str, n: int = 40, seed: int = 1) -> SimulatedPoses:
    return simulate(setup, n, robot_noise=(0.01, 0.01), camera_noise=(0.02, 0.05), seed=seed)


def covariances(Jg: Array, var: Array) -> Array:
    """Reference Σ_i = diag(v_rc I, v_t I) + v_rg Jr Jrᵀ in numpy."""
    Jr = Jg[..., :3]
    S = var[2] * (Jr @ np.swapaxes(Jr, -1, -2))
    S[..., :3, :3] += var[0] * np.eye(3)
    S[..., 3:, 3:] += var[1] * np.eye(3)
    return S


# -- residual kernels ---------------------------------------------------------------------------


@pytest.mark.parametrize("setup", SETUPS)
def test_residuals_broadcast_over_hypotheses_as_a_loop_would(setup: str) -> None:
    sim = noisy_scene(setup)
    G, C = sim.T_base_gripper, sim.T_camera_target
    rng = np.random.default_rng(0)
    Xs, Ys = [], []
    for _ in range(5):
        d = rng.normal(scale=0.05, size=6)
        X, Y = sim.X.copy(), sim.Y.copy()
        X[:3, 3] += d[:3]
        Y[:3, 3] += d[3:]
        Xs.append(X)
        Ys.append(Y)
    X5, Y5 = np.stack(Xs), np.stack(Ys)
    batch, _, _ = pose_residuals(X5[:, None], Y5[:, None], G, C, setup, jacobians=False)
    assert batch.shape == (5, len(G), 6)
    for k in range(5):
        one, J, Jg = pose_residuals(X5[k], Y5[k], G, C, setup)
        assert_allclose(batch[k], one, rtol=0, atol=0)
        assert J is not None and Jg is not None
        assert J.shape == (len(G), 6, 12) and Jg.shape == (len(G), 6, 6)


@pytest.mark.parametrize("setup", SETUPS)
def test_residual_kernels_accept_strided_input_and_out(setup: str) -> None:
    sim = noisy_scene(setup)
    G, C = sim.T_base_gripper, sim.T_camera_target
    kernel = _core.he_residual_eih if setup == "eye-in-hand" else _core.he_residual_eth
    only = _core.he_residual_only_eih if setup == "eye-in-hand" else _core.he_residual_only_eth
    r, J, Jg = kernel(sim.X, sim.Y, G, C)
    # Fortran-ordered and every-other-pose views give the same numbers.
    Gf, Cf = np.asfortranarray(G), np.asfortranarray(C)
    r2, J2, Jg2 = kernel(sim.X.T.copy().T, sim.Y, Gf, Cf)
    assert_allclose(r2, r, rtol=0, atol=0)
    assert_allclose(J2, J, rtol=0, atol=0)
    assert_allclose(Jg2, Jg, rtol=0, atol=0)
    assert_allclose(only(sim.X, sim.Y, G[::2], C[::2]), r[::2], rtol=0, atol=0)
    out = np.empty((len(G), 6))
    assert only(sim.X, sim.Y, G, C, out=out) is out
    assert_allclose(out, r, rtol=0, atol=0)


# -- whitening and the noise likelihood ------------------------------------------------------


@pytest.mark.parametrize("setup", SETUPS)
@pytest.mark.parametrize("columns", [1, 13])
def test_whiten_matches_numpy_cholesky(setup: str, columns: int) -> None:
    sim = noisy_scene(setup)
    r, J, Jg = pose_residuals(sim.X, sim.Y, sim.T_base_gripper, sim.T_camera_target, setup)
    assert J is not None and Jg is not None
    a = np.concatenate([r[..., None], J], axis=-1)[..., :columns]
    K = np.linalg.cholesky(covariances(Jg, VAR))
    assert_allclose(_core.he_whiten(a, Jg, VAR), np.linalg.solve(K, a), rtol=1e-12, atol=1e-12)
    w, Jw = _whiten(r, J, Jg, VAR)
    assert Jw is not None
    assert_allclose(w, np.linalg.solve(K, r[..., None])[..., 0], rtol=1e-12, atol=1e-12)
    assert_allclose(Jw, np.linalg.solve(K, J), rtol=1e-12, atol=1e-10)


def test_whiten_gives_nan_where_the_covariance_is_not_positive_definite() -> None:
    sim = noisy_scene("eye-in-hand", 4)
    r, _, Jg = pose_residuals(sim.X, sim.Y, sim.T_base_gripper, sim.T_camera_target, "eye-in-hand")
    var = np.stack([VAR, [-1.0, VAR[1], VAR[2]], VAR, [VAR[0], 0.0, 0.0]])
    out = _core.he_whiten(r[..., None], Jg, var)[..., 0]
    assert np.isfinite(out[[0, 2]]).all()
    assert np.isnan(out[[1, 3]]).all()


@pytest.mark.parametrize("setup", SETUPS)
def test_noise_likelihood_value_gradient_and_hessian(setup: str) -> None:
    sim = noisy_scene(setup)
    r, _, Jg = pose_residuals(sim.X, sim.Y, sim.T_base_gripper, sim.T_camera_target, setup)
    assert Jg is not None
    S = covariances(Jg, VAR)
    value, _, _ = _core.he_noise_nll(r, Jg, VAR)
    expected = np.linalg.slogdet(S)[1] + np.einsum("ni,nij,nj->n", r, np.linalg.inv(S), r)
    assert_allclose(value, expected, rtol=1e-12, atol=1e-9)

    def total(theta: Array) -> tuple[float, Array, Array]:
        v, g, h = _core.he_noise_nll(r, Jg, VAR * np.exp(theta))
        return float(v.sum()), g.sum(axis=0), h.sum(axis=0)

    theta = np.array([0.4, -0.3, 0.2])
    f0, g0, h0 = total(theta)
    step = 1e-5
    fd_g, fd_h = np.zeros(3), np.zeros((3, 3))
    for k in range(3):
        e = np.zeros(3)
        e[k] = step
        fd_g[k] = (total(theta + e)[0] - total(theta - e)[0]) / (2 * step)
        fd_h[:, k] = (total(theta + e)[1] - total(theta - e)[1]) / (2 * step)
    assert_allclose(g0, fd_g, rtol=1e-6, atol=1e-6 * abs(f0))
    assert_allclose(h0, fd_h, rtol=1e-6, atol=1e-6 * np.abs(h0).max())
    assert_allclose(h0, h0.T, rtol=1e-12, atol=1e-12 * np.abs(h0).max())


def test_noise_likelihood_is_infinite_for_a_covariance_that_is_not_positive_definite() -> None:
    sim = noisy_scene("eye-to-hand", 3)
    r, _, Jg = pose_residuals(sim.X, sim.Y, sim.T_base_gripper, sim.T_camera_target, "eye-to-hand")
    value, grad, hess = _core.he_noise_nll(r, Jg, np.array([-1.0, 1.0, 1.0]))
    assert np.isposinf(value).all()
    assert not grad.any() and not hess.any()


# -- the Newton minimiser of the noise estimation ---------------------------------------------


def quadratic(centre: Array, A: Array) -> Callable[[Array], tuple[float, Array, Array]]:
    def f(x: Array) -> tuple[float, Array, Array]:
        d = x - centre
        return float(0.5 * d @ A @ d), A @ d, A

    return f


def test_newton_finds_an_interior_minimum() -> None:
    A = np.array([[4.0, 1.0, 0.0], [1.0, 3.0, 0.5], [0.0, 0.5, 2.0]])
    centre = np.array([1.5, -2.0, 0.7])
    x = _newton_minimize(quadratic(centre, A), np.zeros(3), bound=30.0)
    assert_allclose(x, centre, rtol=0, atol=1e-9)


def test_newton_holds_a_variable_on_the_bound_and_optimises_the_others() -> None:
    A = np.array([[2.0, 0.5, 0.0], [0.5, 1.0, 0.0], [0.0, 0.0, 1.0]])
    centre = np.array([-40.0, 1.0, 2.0])  # x0 wants to go below the bound -30
    x = _newton_minimize(quadratic(centre, A), np.zeros(3), bound=30.0)
    assert x[0] == -30.0
    # With x0 held at -30 the others minimise 0.5 dᵀ A d: d1 = -0.5 d0 / 1, d2 = 0.
    assert_allclose(x[1:], [1.0 - 0.5 * 10.0, 2.0], rtol=0, atol=1e-8)


def test_newton_handles_an_indefinite_hessian() -> None:
    # f = x0⁴ - 2 x0² + x1² + x2²: Hessian indefinite at 0, minima at x0 = ±1.
    def f(x: Array) -> tuple[float, Array, Array]:
        value = x[0] ** 4 - 2 * x[0] ** 2 + x[1] ** 2 + x[2] ** 2
        grad = np.array([4 * x[0] ** 3 - 4 * x[0], 2 * x[1], 2 * x[2]])
        hess = np.diag([12 * x[0] ** 2 - 4, 2.0, 2.0])
        return float(value), grad, hess

    x = _newton_minimize(f, np.array([0.1, 1.0, -1.0]), bound=30.0)
    assert_allclose(x, [1.0, 0.0, 0.0], rtol=0, atol=1e-8)


# -- the batched minimal-set hypotheses of the robust start ----------------------------------


@pytest.mark.parametrize("setup", SETUPS)
def test_minimal_hypotheses_are_exact_on_noise_free_poses(setup: str) -> None:
    sim = simulate(setup, 12, seed=5)
    G, C = _core.mattodq(sim.T_base_gripper), _core.mattodq(sim.T_camera_target)
    triples = np.array([[0, 1, 2], [3, 7, 11], [10, 4, 6]])
    X, Y, usable = _minimal_hypotheses(G, C, setup, triples)
    assert usable.all()
    L = sim.length_scale
    for k in range(3):
        assert_allclose(X[k][:3, :3], sim.X[:3, :3], rtol=0, atol=1e-12)
        assert_allclose(X[k][:3, 3], sim.X[:3, 3], rtol=0, atol=1e-12 * L)
        assert_allclose(Y[k][:3, :3], sim.Y[:3, :3], rtol=0, atol=1e-12)
        assert_allclose(Y[k][:3, 3], sim.Y[:3, 3], rtol=0, atol=1e-12 * L)


@pytest.mark.parametrize("setup", SETUPS)
def test_minimal_hypotheses_match_the_one_set_solver_on_noisy_poses(setup: str) -> None:
    sim = noisy_scene(setup, 12, seed=3)
    G, C = _core.mattodq(sim.T_base_gripper), _core.mattodq(sim.T_camera_target)
    triples = np.array([[0, 1, 2], [3, 7, 11], [10, 4, 6], [5, 8, 9]])
    X, _, usable = _minimal_hypotheses(G, C, setup, triples)
    assert usable.all()
    for k, t in enumerate(triples):
        one = solve_daniilidis(*motions(G[t], C[t], select_pairs(3, "all"), setup)).X
        assert_allclose(X[k], _core.dqtomat(one), rtol=0, atol=1e-10 * sim.length_scale)


def test_minimal_hypotheses_flag_sets_that_do_not_determine_x() -> None:
    sim = simulate("eye-in-hand", 6, seed=5)
    Gm, Cm = sim.T_base_gripper, sim.T_camera_target
    # Two more stations: pose 0 turned about the gripper's own z axis, so that the
    # motions among poses 0, 6 and 7 all rotate about one axis; C from G X C = Y.
    extra = []
    for a in (0.4, 0.9):
        S = np.eye(4)
        S[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
        extra.append(Gm[0] @ S)
    G2 = np.concatenate([Gm, extra])
    C2 = np.concatenate([Cm, [np.linalg.inv(sim.X) @ np.linalg.inv(T) @ sim.Y for T in extra]])
    G, C = _core.mattodq(G2), _core.mattodq(C2)
    _, _, usable = _minimal_hypotheses(G, C, "eye-in-hand", np.array([[0, 6, 7], [0, 1, 2]]))
    assert usable.tolist() == [False, True]


# -- single-threaded BLAS ---------------------------------------------------------------------


def blas_threads() -> list[int]:
    return [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]


def test_single_threaded_blas_limits_and_restores() -> None:
    before = blas_threads()
    assert before, "numpy's BLAS is not visible to threadpoolctl"
    with single_threaded_blas():
        assert blas_threads() == [1] * len(before)
        with single_threaded_blas():
            assert blas_threads() == [1] * len(before)
        assert blas_threads() == [1] * len(before)
    assert blas_threads() == before


# -- the restricted (REML) term of the noise estimation ---------------------------------------


@pytest.mark.parametrize("setup", SETUPS)
def test_restricted_term_value_gradient_and_hessian(setup: str) -> None:
    sim = noisy_scene(setup, 15)
    r, J, Jg = pose_residuals(sim.X, sim.Y, sim.T_base_gripper, sim.T_camera_target, setup)
    assert J is not None and Jg is not None
    U = np.zeros((len(r), 6, 9))
    U[:, :3, 0:3] = np.eye(3)
    U[:, 3:, 3:6] = np.eye(3)
    U[:, :, 6:9] = Jg[:, :, :3]
    value, grad, hess = _restricted_term(J, U, VAR)
    S = covariances(Jg, VAR)
    H = np.einsum("nia,nij,njb->ab", J, np.linalg.inv(S), J)
    assert value == pytest.approx(np.linalg.slogdet(H)[1], rel=1e-12)
    step = 1e-6
    fd_g, fd_h = np.zeros(3), np.zeros((3, 3))
    for k in range(3):
        e = np.zeros(3)
        e[k] = step * VAR[k]
        fd_g[k] = (_restricted_term(J, U, VAR + e)[0] - _restricted_term(J, U, VAR - e)[0]) / (2 * e[k])
        fd_h[:, k] = (_restricted_term(J, U, VAR + e)[1] - _restricted_term(J, U, VAR - e)[1]) / (2 * e[k])
    assert_allclose(grad, fd_g, rtol=1e-6)
    assert_allclose(hess, fd_h, rtol=1e-5, atol=1e-6 * np.abs(hess).max())


def test_invert_rigid_is_the_exact_inverse_on_any_batch_shape() -> None:
    sim = noisy_scene("eye-in-hand", 6)
    T = sim.T_base_gripper.reshape(2, 3, 4, 4)
    inv = invert_rigid(T)
    assert inv.shape == (2, 3, 4, 4)
    assert_allclose(inv @ T, np.broadcast_to(np.eye(4), T.shape), rtol=0, atol=1e-14)
    assert_allclose(inv, np.linalg.inv(T), rtol=0, atol=1e-13)
    assert_allclose(invert_rigid(sim.X), np.linalg.inv(sim.X), rtol=0, atol=1e-14)
