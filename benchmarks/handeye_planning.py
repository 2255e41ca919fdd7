"""Which poses to record: the pose planner against random poses and the usual rule, on simulated scenes.

Every scene is :func:`dualquat.handeye.simulate` with its default X and Y and
``--candidates`` (1,000) noise-free reachable stations as the candidates (the camera
sees the target at every one).  From them each design picks ``--poses`` (8):

- ``random``: a uniform random subset;
- ``rule``: the usual rule of thumb, greedy max-min rotation
  (:func:`dualquat.handeye.planning.select.max_min_rotation`: each next pose the one
  farthest in rotation from those chosen; the first is candidate 0, a random station);
- ``greedy``: the planner's greedy selection alone (A criterion, rank-6 updates), no
  exchange;
- ``plan A``, ``plan D``: :func:`dualquat.handeye.plan_poses` with the A (default, no
  tolerance) and D criteria, given the true X, Y and noise levels.

Each design's poses are then measured ``--draws`` times (``simulate(...,
stations=...)``: robot noise 1 mrad / 1 mm, camera noise 2 mrad / 5 mm per axis, the
simulator's command-line defaults; draw d of scene s has the same seed for every
design) and calibrated with ``calibrate(..., method="auto")`` (noise estimated from
the poses).  Printed, per setup:

1. **accuracy**: the median X rotation and translation errors over all scenes and
   draws, their ratios to random and to the rule (± a bootstrap standard error over
   scenes), the median predicted sigma, and the observed RMS error divided by the RMS
   predicted sigma (1 = the prediction is honest).  Targets (printed, never
   asserted): plan <= 0.8x random and <= 1.0x rule in both; predicted within 20 %.
2. **guesses**: plans made with X and Y each rotated by θ about a random axis and
   shifted by d in a random direction: their X errors (same draws) divided by those of
   the plan made with the truth, and the ratio of their true predicted sigmas (exact,
   no noise).  Target: at 10 degrees and 5 cm within 1.1x.
3. **optimality**: the A criterion of the rule's, greedy's and the plan's designs (as
   ratios to the rule's), and the plan's against the best of five exchanges started from
   random designs (``--optimality-scenes``, 20 per setup).
4. **speed**: ``plan_poses`` choosing 15 of 5,000 candidates (target: under 2 s), and
   8 of 1,000; median of 7 runs (``_timing.measure``), with the greedy selection alone
   beside it.

    python benchmarks/handeye_planning.py                 # 100 scenes, 4 draws (about 11 minutes)
    python benchmarks/handeye_planning.py --quick         # 10 scenes, 2 draws
    python benchmarks/handeye_planning.py --parts speed

Never asserts; exits 0.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from dataclasses import dataclass

import numpy as np
from _env import source_state, version
from _timing import format_seconds, measure
from numpy.typing import NDArray

from dualquat.handeye import SimulatedPoses, calibrate, plan_poses, simulate
from dualquat.handeye.model import NoiseLevels
from dualquat.handeye.planning.information import candidate_factors, x_covariance, x_sigma
from dualquat.handeye.planning.plan import regularised
from dualquat.handeye.planning.select import Criterion, exchange, greedy, max_min_rotation

Array = NDArray[np.float64]

SETUPS = ("eye-in-hand", "eye-to-hand")
ROBOT_NOISE = (0.001, 0.001)
CAMERA_NOISE = (0.002, 0.005)
NOISE = NoiseLevels.from_sides(ROBOT_NOISE, CAMERA_NOISE)
DESIGNS = ("random", "rule", "greedy", "plan A", "plan D")
GUESS_ERRORS = ((0.0, 0.0), (5.0, 0.025), (10.0, 0.05), (20.0, 0.10), (30.0, 0.15), (45.0, 0.25))
#: Seeds of the noise draws start here (the scenes use 0 .. scenes - 1).
DRAW_SEED = 10_000_000


def verdict(ok: NDArray[np.bool_]) -> str:
    return "MET" if bool(np.all(ok)) else "NOT MET"


def x_error(truth: Array, X: Array) -> tuple[float, float]:
    """Rotation angle (degrees) and translation length of X's error."""
    cos = (np.trace(truth[:3, :3].T @ X[:3, :3]) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))), float(np.linalg.norm(truth[:3, 3] - X[:3, 3]))


def predicted(A: Array, design: list[int]) -> tuple[float, float]:
    """The true predicted sigma of X (degrees, metres) of a design, from the truth's information."""
    Ad = A[design]
    s = x_sigma(x_covariance(np.einsum("nia,nib->ab", Ad, Ad)))
    return s.rotation_deg, s.translation


def default_weights(A: Array) -> Array:
    """The planner's default A weights: each block by its value with every candidate."""
    P = x_covariance(np.einsum("nia,nib->ab", A, A))
    return np.repeat([1.0 / np.trace(P[:3, :3]), 1.0 / np.trace(P[3:, 3:])], 3)


def measurements(sim: SimulatedPoses, setup: str, scene: int, draws: int) -> list[tuple[Array, Array]]:
    """`draws` noisy measurements ``(T_base_gripper, T_camera_target)`` of every candidate of a scene.

    Every design takes its poses from the same measurements, so that designs sharing a
    pose share its noise (common random numbers: the comparisons are paired).
    """
    out = []
    for d in range(draws):
        meas = simulate(
            setup,
            robot_noise=ROBOT_NOISE,
            camera_noise=CAMERA_NOISE,
            X=sim.X,
            Y=sim.Y,
            stations=sim.T_base_gripper_true,
            seed=DRAW_SEED + 1000 * scene + d,
        )
        out.append((meas.T_base_gripper, meas.T_camera_target))
    return out


def measured_errors(sim: SimulatedPoses, setup: str, design: list[int], pool: list[tuple[Array, Array]]) -> Array:
    """X errors ``(draws, 2)`` of ``calibrate(method="auto")`` on the design's poses of each measurement."""
    out = np.empty((len(pool), 2))
    for d, (G, C) in enumerate(pool):
        result = calibrate(G[design], C[design], setup, method="auto")
        out[d] = x_error(sim.X, result.X)
    return out


def perturbed(T: Array, angle_deg: float, shift: float, rng: np.random.Generator) -> Array:
    """`T` rotated by `angle_deg` about a random axis (own frame) and shifted by `shift` in a random direction."""
    from dualquat.quaternion import as_matrix, from_rotvec

    axis = rng.standard_normal(3)
    axis /= np.linalg.norm(axis)
    direction = rng.standard_normal(3)
    direction /= np.linalg.norm(direction)
    out = np.array(T)
    out[:3, :3] = T[:3, :3] @ np.asarray(as_matrix(from_rotvec(math.radians(angle_deg) * axis)))
    out[:3, 3] = T[:3, 3] + shift * direction
    return out


@dataclass
class SceneResult:
    errors: dict[str, Array]  # design -> (draws, 2)
    sigma: dict[str, tuple[float, float]]  # design -> predicted (deg, m)
    guess_errors: dict[int, Array]  # guess level -> (draws, 2)
    guess_sigma: dict[int, tuple[float, float]]
    guess_same: dict[int, bool]


def run_scene(setup: str, scene: int, args: argparse.Namespace, guesses: bool) -> SceneResult:
    sim = simulate(setup, args.candidates, seed=scene)
    G = sim.T_base_gripper_true
    A = candidate_factors(G, sim.X, sim.Y, setup, NOISE)
    n = args.poses
    rng = np.random.default_rng([scene, 1])
    designs = {
        "random": [int(i) for i in rng.choice(len(G), n, replace=False)],
        "rule": max_min_rotation(G, n),
        "greedy": greedy(A, n, regularised(np.zeros((12, 12)), A), Criterion("A", default_weights(A))),
    }
    for kind in ("A", "D"):
        plan = plan_poses(G, setup, n, sim.X, sim.Y, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, criterion=kind)
        designs[f"plan {kind}"] = [int(i) for i in plan.indices]
    pool = measurements(sim, setup, scene, args.draws)
    errors = {k: measured_errors(sim, setup, d, pool) for k, d in designs.items()}
    sigma = {k: predicted(A, d) for k, d in designs.items()}
    guess_errors: dict[int, Array] = {}
    guess_sigma: dict[int, tuple[float, float]] = {}
    guess_same: dict[int, bool] = {}
    if guesses:
        grng = np.random.default_rng([scene, 2])
        for level, (angle, shift) in enumerate(GUESS_ERRORS):
            if level == 0:
                design = designs["plan A"]
            else:
                Xg, Yg = perturbed(sim.X, angle, shift, grng), perturbed(sim.Y, angle, shift, grng)
                plan = plan_poses(G, setup, n, Xg, Yg, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE)
                design = [int(i) for i in plan.indices]
            guess_sigma[level] = predicted(A, design)
            guess_same[level] = set(design) == set(designs["plan A"])
            if level == 0:
                guess_errors[level] = errors["plan A"]
            elif args.guess_draws_all or GUESS_ERRORS[level] in ((10.0, 0.05), (30.0, 0.15)):
                guess_errors[level] = measured_errors(sim, setup, design, pool)
    return SceneResult(errors, sigma, guess_errors, guess_sigma, guess_same)


def median_ratio(a: Array, b: Array) -> Array:
    """Ratio of the medians of errors ``(scenes, draws, 2)``, per component."""
    return np.median(a.reshape(-1, 2), axis=0) / np.median(b.reshape(-1, 2), axis=0)


def bootstrap_se(a: Array, b: Array, rng: np.random.Generator, rounds: int = 400) -> Array:
    """Standard error of :func:`median_ratio` by resampling whole scenes."""
    k = len(a)
    samples = [median_ratio(a[idx], b[idx]) for idx in (rng.integers(0, k, k) for _ in range(rounds))]
    return np.std(samples, axis=0)


def print_accuracy(setup: str, results: list[SceneResult], args: argparse.Namespace) -> None:
    E = {k: np.stack([r.errors[k] for r in results]) for k in DESIGNS}  # (scenes, draws, 2)
    S = {k: np.array([r.sigma[k] for r in results]) for k in DESIGNS}  # (scenes, 2)
    rng = np.random.default_rng(0)
    print(
        f"\n{setup}: X error after {args.poses} poses of {args.candidates} candidates, "
        f"{len(results)} scenes x {args.draws} draws, calibrate(method='auto')"
    )
    head = (
        f"{'design':<8} | {'rot med':>9} {'/random':>13} {'/rule':>13} {'pred':>8} {'obs/pred':>8} | "
        f"{'tr med':>8} {'/random':>13} {'/rule':>13} {'pred':>7} {'obs/pred':>8}"
    )
    print(head)
    print("-" * len(head))
    for k in DESIGNS:
        med = np.median(E[k].reshape(-1, 2), axis=0)
        to_random, to_rule = median_ratio(E[k], E["random"]), median_ratio(E[k], E["rule"])
        se_random, se_rule = bootstrap_se(E[k], E["random"], rng), bootstrap_se(E[k], E["rule"], rng)
        pred = np.median(S[k], axis=0)
        obs_pred = np.sqrt(np.mean(E[k] ** 2, axis=(0, 1)) / np.mean(S[k] ** 2, axis=0))
        cells = []
        for c, scale, unit in ((0, 1.0, "°"), (1, 1e3, "mm")):
            r1 = "1" if k == "random" else f"{to_random[c]:.3f}±{se_random[c]:.3f}"
            r2 = "1" if k == "rule" else f"{to_rule[c]:.3f}±{se_rule[c]:.3f}"
            width = 9 if c == 0 else 8
            cells.append(
                f"{med[c] * scale:>{width - len(unit)}.4g}{unit} {r1:>13} {r2:>13} "
                f"{pred[c] * scale:>{(8 if c == 0 else 7) - len(unit)}.4g}{unit} {obs_pred[c]:>8.3f}"
            )
        print(f"{k:<8} | {cells[0]} | {cells[1]}")
    print(
        "rot/tr med: median X error; /random, /rule: ratio of medians ± bootstrap SE over scenes; "
        "pred: median predicted sigma (sqrt trace); obs/pred: RMS error / RMS predicted sigma"
    )
    rms = {k: np.sqrt(np.mean(E[k] ** 2, axis=(0, 1))) for k in DESIGNS}
    print("RMS X error (what sigma measures) relative to random and to the rule, rotation / translation:")
    for k in DESIGNS:
        a, b = rms[k] / rms["random"], rms[k] / rms["rule"]
        print(f"  {k:<8} /random {a[0]:.3f} / {a[1]:.3f}   /rule {b[0]:.3f} / {b[1]:.3f}")
    to_random, to_rule = median_ratio(E["plan A"], E["random"]), median_ratio(E["plan A"], E["rule"])
    obs_pred = np.sqrt(np.mean(E["plan A"] ** 2, axis=(0, 1)) / np.mean(S["plan A"] ** 2, axis=0))
    print(
        f"target: plan A <= 0.8x random (rot, tr {to_random[0]:.3f}, {to_random[1]:.3f}): {verdict(to_random <= 0.8)}"
    )
    print(f"target: plan A <= 1.0x rule (rot, tr {to_rule[0]:.3f}, {to_rule[1]:.3f}): {verdict(to_rule <= 1.0)}")
    ok = np.abs(obs_pred - 1.0) <= 0.2
    print(f"target: predicted sigma within 20 % (obs/pred {obs_pred[0]:.3f}, {obs_pred[1]:.3f}): {verdict(ok)}")


def print_guesses(setup: str, results: list[SceneResult]) -> None:
    print(f"\n{setup}: plans made with wrong X and Y guesses, relative to the plan made with the truth")
    head = (
        f"{'guess error':<16} | {'X error ratio (rot, tr)':>23} | {'true sigma ratio: median':>24} "
        f"{'p90':>13} {'max':>13} | {'same poses':>10}"
    )
    print(head)
    print("-" * len(head))
    E0 = np.stack([r.guess_errors[0] for r in results])
    S0 = np.array([r.guess_sigma[0] for r in results])
    for level, (angle, shift) in enumerate(GUESS_ERRORS):
        if level == 0:
            continue
        ratio_s = np.array([r.guess_sigma[level] for r in results]) / S0
        same = np.mean([r.guess_same[level] for r in results])
        if level in results[0].guess_errors:
            ratio = median_ratio(np.stack([r.guess_errors[level] for r in results]), E0)
            err = f"{ratio[0]:.3f}, {ratio[1]:.3f}"
        else:
            err = "-"
        med, p90, top = np.median(ratio_s, axis=0), np.quantile(ratio_s, 0.9, axis=0), ratio_s.max(axis=0)
        print(
            f"{angle:>4.0f} deg, {100 * shift:>4.1f} cm | {err:>23} | {med[0]:>11.3f}, {med[1]:.3f} "
            f"{p90[0]:>6.3f}, {p90[1]:.3f} {top[0]:>6.3f}, {top[1]:.3f} | {100 * same:>9.0f}%"
        )
    level = GUESS_ERRORS.index((10.0, 0.05))
    if level in results[0].guess_errors:
        ratio = median_ratio(np.stack([r.guess_errors[level] for r in results]), E0)
        print(
            f"target: 10 deg, 5 cm X error within 1.1x (rot, tr {ratio[0]:.3f}, {ratio[1]:.3f}): "
            f"{verdict(ratio <= 1.1)}"
        )
    print(
        "X error ratio: ratio of the median errors over all scenes and draws (same measurements); true sigma "
        "ratio: predicted sigma of the guess plan over the true plan's, both from the truth's information; "
        "same poses: scenes where the guess plan chose the same poses"
    )


def print_optimality(scenes: int, args: argparse.Namespace) -> None:
    """Exchange from greedy against the best of 5 exchanges from random designs, on the A criterion."""
    print(f"\noptimality: {args.poses} of {args.candidates}, A criterion, {scenes} scenes per setup")
    head = f"{'setup':<12} | {'rule':>6} {'greedy':>7} {'plan':>6} | {'plan / best of 5 random restarts':>33}"
    print(head)
    print("-" * len(head))
    for setup in SETUPS:
        ratios, restart = [], []
        for s in range(scenes):
            sim = simulate(setup, args.candidates, seed=s)
            G = sim.T_base_gripper_true
            A = candidate_factors(G, sim.X, sim.Y, setup, NOISE)
            crit = Criterion("A", default_weights(A))
            start = regularised(np.zeros((12, 12)), A)

            def value(design: list[int], A: Array = A, crit: Criterion = crit, start: Array = start) -> float:
                return crit.value(start + np.einsum("nia,nib->ab", A[design], A[design]))

            g = greedy(A, args.poses, start, crit)
            plan = exchange(A, g, start, crit)
            rng = np.random.default_rng([s, 3])
            best = min(
                value(exchange(A, [int(i) for i in rng.choice(len(G), args.poses, replace=False)], start, crit))
                for _ in range(5)
            )
            rule = value(max_min_rotation(G, args.poses))
            ratios.append([1.0, value(g) / rule, value(plan) / rule])
            restart.append(value(plan) / min(best, value(plan)))
        r, q = np.median(ratios, axis=0), np.array(restart)
        print(
            f"{setup:<12} | {r[0]:>6.3f} {r[1]:>7.3f} {r[2]:>6.3f} | "
            f"median {np.median(q):.5f}, max {q.max():.5f}, scenes > 1.001: {int((q > 1.001).sum())}"
        )
    print("criterion value (weighted variance sum) relative to the rule's, medians; 1 = as good as the best restart")


def print_speed(repeats: int) -> None:
    print("\nspeed: plan_poses (A criterion, default weights), median of repeated runs")
    head = f"{'case':<34} | {'plan_poses':>10} | {'greedy only':>11} | target"
    print(head)
    print("-" * len(head))
    for setup in SETUPS:
        for n, N in ((15, 5000), (8, 1000)):
            sim = simulate(setup, N, seed=1)
            G = sim.T_base_gripper_true

            def run_plan(G: Array = G, sim: SimulatedPoses = sim, n: int = n, setup: str = setup) -> object:
                return plan_poses(G, setup, n, sim.X, sim.Y, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE)

            def run_greedy(G: Array = G, sim: SimulatedPoses = sim, n: int = n, setup: str = setup) -> object:
                A = candidate_factors(G, sim.X, sim.Y, setup, NOISE)
                return greedy(A, n, regularised(np.zeros((12, 12)), A), Criterion("A", default_weights(A)))

            t_plan = measure(run_plan, repeats=repeats, min_sample_time=0.0)
            t_greedy = measure(run_greedy, repeats=repeats, min_sample_time=0.0)
            target = f"{verdict(np.array([t_plan.median < 2.0]))} (< 2 s)" if N == 5000 else ""
            print(
                f"{setup + f': {n} of {N}':<34} | {format_seconds(t_plan.median, 's'):>10} | "
                f"{format_seconds(t_greedy.median, 's'):>11} | {target}"
            )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenes", type=int, default=100)
    p.add_argument("--draws", type=int, default=4, help="noise draws per scene and design (default 4)")
    p.add_argument("--candidates", type=int, default=1000)
    p.add_argument("--poses", type=int, default=8)
    p.add_argument("--parts", default="accuracy,guesses,optimality,speed")
    p.add_argument("--optimality-scenes", type=int, default=20)
    p.add_argument("--guess-draws-all", action="store_true", help="calibrate every guess level, not two")
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--quick", action="store_true", help="10 scenes, 2 draws, 3 timing runs")
    args = p.parse_args(argv)
    if args.quick:
        args.scenes, args.draws, args.repeats = 10, 2, 3
    parts = set(args.parts.split(","))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    print(
        f"dualquat {source_state()}; numpy {np.__version__}, scipy {version('scipy')}; "
        f"Python {platform.python_version()}, {platform.machine()}, {os.cpu_count()} CPUs, load {load:.1f}"
    )
    robot, camera = ROBOT_NOISE, CAMERA_NOISE
    print(f"noise per axis: robot {robot[0]} rad, {robot[1]} m; camera {camera[0]} rad, {camera[1]} m")
    if parts & {"accuracy", "guesses"}:
        for setup in SETUPS:
            start = time.perf_counter()
            results = [run_scene(setup, s, args, "guesses" in parts) for s in range(args.scenes)]
            if "accuracy" in parts:
                print_accuracy(setup, results, args)
            if "guesses" in parts:
                print_guesses(setup, results)
            print(f"({time.perf_counter() - start:.0f} s)")
            sys.stdout.flush()
    if "optimality" in parts:
        print_optimality(min(args.optimality_scenes, args.scenes), args)
    if "speed" in parts:
        print_speed(args.repeats)
    return 0


if __name__ == "__main__":
    sys.exit(main())
