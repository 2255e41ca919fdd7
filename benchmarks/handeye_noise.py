"""Hand-eye accuracy when the noise is what real pose sources make (issue 13): auto against plain baselines.

Conditions (both setups, ``--trials`` sequences each, seeds fixed), from
``dualquat.handeye.simulate``'s realistic pose sources:

- ``pnp``: camera poses from PnP on a 9 x 6 chessboard (0.5 px pixel noise), robot
  poses with small isotropic pose noise; 20 poses;
- ``joints``: a UR5 arm with joint-encoder noise reporting through its kinematics,
  camera poses with small isotropic noise; 20 poses;
- ``dh``: the same arm with uncalibrated link lengths and offsets (DH errors) and a little
  joint noise; 20 poses;
- ``wrist``: only the wrist joints move (weak excitation), PnP camera; 20 poses;
- ``mixed``: 200 poses in blocks of motion families (every joint, the wrist, the arm,
  ...), joint noise, DH errors and the PnP camera.

Methods, on identical data: ``auto`` (``calibrate(G, C, setup)``); ``auto+Σ``, auto given
the true per-pose covariances (``calibrate(..., camera_covariance=, robot_covariance=)``
when that keyword exists, n/a otherwise); every closed form (``calibrate(method=m)``,
m in daniilidis, tsai, park, horaud, andreff, shah, li); and every closed form followed by
a plain unweighted isotropic Levenberg-Marquardt refinement of X and Y over all poses, as
other tools do: ``dualquat.handeye.model.refine(..., noise=NoiseLevels(camera_rotation=1,
robot_rotation=0, translation=1))``, i.e. the sum of squared rotation residuals in
radians plus squared translation residuals in metres of every pose's chain (the
residual ``(log(R̂ᵀ R_C), t_C - t̂)`` of ``dualquat.handeye.model.residuals``) with the
identity as every pose's covariance.

Measured: median X errors (rotation angle of ``R_trueᵀ R``, translation length); the
best baseline per condition and its ratio to auto (targets: auto / best at most 1.0 on
every condition, at most 0.85 on pnp); the Cramér-Rao bound of X with the true per-pose
covariances (Fisher information ``Σ J_iᵀ Σ_i⁻¹ J_i`` at the truth, ``Σ_i = J_g,i
Σ_robot,i J_g,iᵀ + Σ_camera,i`` with the robot-noise Jacobian ``J_g`` of
``pose_residuals``), each auto's MSE against it (target for auto+Σ on pnp: at most
1.1x), and the reported 1-sigma against the observed RMS error (target: within 20 %).
Part 5 re-runs the camodocal residuals of ``benchmarks/handeye_accuracy.py`` part 5 and
prints auto's noise model and levels.  Targets are printed as met / NOT met, never
asserted; the script exits 0.

    python benchmarks/handeye_noise.py                  # the full run: 50 sequences per condition and setup
    python benchmarks/handeye_noise.py --quick          # smoke run: 4 sequences
    python benchmarks/handeye_noise.py --conditions pnp dh --trials 20
"""

from __future__ import annotations

import argparse
import datetime
import inspect
import os
import platform
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from _env import source_state, version

from dualquat.handeye import calibrate, simulate
from dualquat.handeye.model import NoiseLevels, fisher_information, pose_residuals, refine
from dualquat.handeye.simulation import ArmRobot, PnPCamera, SimulatedPoses

SETUPS = ("eye-in-hand", "eye-to-hand")
SHORT = {"eye-in-hand": "EiH", "eye-to-hand": "EtH"}
CLOSED_FORMS = ("daniilidis", "tsai", "park", "horaud", "andreff", "shah", "li")
AUTO, AUTO_COV = "auto", "auto+Σ"
BASELINES = [*CLOSED_FORMS, *(f"{m}+LM" for m in CLOSED_FORMS)]
METHODS = [AUTO, AUTO_COV, *BASELINES]
# The plain refinement of the baselines: every pose's residual covariance the identity
# (rotation in radians, translation in metres; no robot rotation term).
PLAIN = NoiseLevels(camera_rotation=1.0, robot_rotation=0.0, translation=1.0)
HAS_COVARIANCE_INPUT = "camera_covariance" in inspect.signature(calibrate).parameters


@dataclass(frozen=True)
class Condition:
    """One kind of sequence: how the poses are measured, and the ratio target of auto / best baseline."""

    key: str
    title: str
    n_poses: int
    seed: int
    target: float
    simulate_kwargs: dict[str, Any] = field(default_factory=dict)


CONDITIONS = [
    Condition(
        "pnp",
        "PnP camera (0.5 px), robot pose noise 0.1 mrad / 0.1 mm",
        20,
        100_000,
        0.85,
        {"camera_model": PnPCamera(pixel_noise=0.5), "robot_noise": (1e-4, 1e-4)},
    ),
    Condition(
        "joints",
        "UR5 arm, joint noise 0.2 mrad; camera pose noise 0.2 mrad / 0.1 mm",
        20,
        200_000,
        1.0,
        {"robot_model": ArmRobot(joint_noise=2e-4), "camera_noise": (2e-4, 1e-4)},
    ),
    Condition(
        "dh",
        "UR5 arm, DH errors 0.3 mm / 0.3 mrad, joint noise 0.05 mrad; camera pose noise 0.2 mrad / 0.1 mm",
        20,
        300_000,
        1.0,
        {"robot_model": ArmRobot(joint_noise=5e-5, dh_error=(3e-4, 3e-4)), "camera_noise": (2e-4, 1e-4)},
    ),
    Condition(
        "wrist",
        "wrist-only motion (joints 3-5, +-30 deg), joint noise 0.1 mrad; PnP camera (0.3 px)",
        20,
        400_000,
        1.0,
        {"robot_model": ArmRobot(joint_noise=1e-4, joints=(3, 4, 5)), "camera_model": PnPCamera(pixel_noise=0.3)},
    ),
    Condition(
        "mixed",
        "200 poses, mixed motion blocks of 10, joint noise 0.1 mrad, DH errors 0.2 mm / 0.2 mrad; PnP camera (0.3 px)",
        200,
        500_000,
        1.0,
        {
            "robot_model": ArmRobot(joint_noise=1e-4, dh_error=(2e-4, 2e-4), joints="mixed"),
            "camera_model": PnPCamera(pixel_noise=0.3),
        },
    ),
]
SETUP_SEED = {"eye-in-hand": 0, "eye-to-hand": 50_000}


# -- per-pose covariances and the Cramér-Rao bound -------------------------------------------


def true_covariances(sim: SimulatedPoses) -> tuple[np.ndarray, np.ndarray]:
    """The true ``(N, 6, 6)`` camera and robot covariances of a scene in the model's convention (metres).

    The simulator's own for the PnP camera and the arm; ``diag(σ_r² I, σ_t² I)`` for the
    pose models (their noise is exactly that, in the same convention).
    """
    n = sim.n_poses

    def pose_model(sigma: tuple[float, float]) -> np.ndarray:
        d = np.array([sigma[0]] * 3 + [sigma[1] * sim.length_scale] * 3) ** 2
        return np.broadcast_to(np.diag(d), (n, 6, 6)).copy()

    camera = sim.camera_covariance if sim.camera_covariance is not None else pose_model(sim.camera_noise)
    robot = sim.robot_covariance if sim.robot_covariance is not None else pose_model(sim.robot_noise)
    return np.asarray(camera), np.asarray(robot)


def fisher_with_covariances(
    X: np.ndarray, Y: np.ndarray, G: np.ndarray, C: np.ndarray, setup: str, camera: np.ndarray, robot: np.ndarray
) -> np.ndarray:
    """Fisher information ``(12, 12)`` of ``(α, a, β, b)`` with per-pose covariances.

    ``Σ_i J_iᵀ Σ_i⁻¹ J_i`` with ``Σ_i = J_g,i Σ_robot,i J_g,iᵀ + Σ_camera,i``: the residual
    model of ``dualquat.handeye.model.residuals`` with each pose's covariances in place of
    its isotropic levels.  Evaluated at the given X, Y (the truth for a bound).
    """
    _, J, Jg = pose_residuals(X, Y, G, C, setup)
    assert J is not None and Jg is not None
    S = np.einsum("nij,njk,nlk->nil", Jg, robot, Jg) + camera
    L = np.linalg.cholesky(S)
    A = np.linalg.solve(L, J)
    return np.asarray(np.einsum("nia,nib->ab", A, A))


def x_bound(F: np.ndarray) -> tuple[float, float]:
    """(E|α|² in rad², E|a|² in m²) of X from the inverse Fisher information."""
    cov = np.linalg.inv(F)
    return float(np.trace(cov[:3, :3])), float(np.trace(cov[3:6, 3:6]))


def check_fisher_helper() -> float:
    """Largest relative difference of :func:`fisher_with_covariances` against the model's isotropic Fisher."""
    worst = 0.0
    for setup in SETUPS:
        sim = simulate(setup, 15, robot_noise=(1e-3, 2e-3), camera_noise=(2e-3, 1e-3), seed=7)
        camera, robot = true_covariances(sim)
        args = (sim.X, sim.Y, sim.T_base_gripper_true, sim.T_camera_target_true, setup)
        ours = fisher_with_covariances(*args, camera, robot)
        model = fisher_information(*args, NoiseLevels.from_sides(sim.robot_noise, sim.camera_noise))
        worst = max(worst, float(np.max(np.abs(ours - model)) / np.max(np.abs(model))))
    return worst


# -- the methods ----------------------------------------------------------------------------


def rotation_angle(R: np.ndarray) -> float:
    s = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return float(np.arctan2(np.linalg.norm(s), 0.5 * (np.trace(R) - 1.0)))


def x_error(X: np.ndarray, X_true: np.ndarray) -> tuple[float, float]:
    """(rotation angle of R_trueᵀ R in rad, |t - t_true| in m)."""
    return rotation_angle(X_true[:3, :3].T @ X[:3, :3]), float(np.linalg.norm(X[:3, 3] - X_true[:3, 3]))


@dataclass
class Outcome:
    """One method on one sequence: its X error and (for auto) its reported 1-sigma."""

    rotation: float = np.nan  # rad
    translation: float = np.nan  # m
    sigma_rotation: float = np.nan  # rad, sqrt(trace) of the reported covariance's block
    sigma_translation: float = np.nan  # m


@dataclass
class Bench:
    failures: dict[str, int] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)

    def timed(self, label: str, fn: Callable[[], Any]) -> Any:
        start = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return fn()
        except Exception:  # degenerate data or a solver failure: counted, shown as missing
            self.failures[label] = self.failures.get(label, 0) + 1
            return None
        finally:
            self.seconds[label] = self.seconds.get(label, 0.0) + time.perf_counter() - start


def auto_outcome(res: Any, X_true: np.ndarray) -> Outcome:
    rot, tra = x_error(np.asarray(res.X), X_true)
    out = Outcome(rot, tra)
    if res.X_sigma is not None:
        out.sigma_rotation = np.radians(res.X_sigma.rotation_deg)
        out.sigma_translation = res.X_sigma.translation
    return out


def run_sequence(bench: Bench, sim: SimulatedPoses) -> dict[str, Outcome]:
    """Every method on one scene (metres)."""
    G, C, setup, X_true = sim.T_base_gripper, sim.T_camera_target, sim.setup, sim.X
    out: dict[str, Outcome] = {m: Outcome() for m in METHODS}
    res = bench.timed(AUTO, lambda: calibrate(G, C, setup))
    if res is not None:
        out[AUTO] = auto_outcome(res, X_true)
    if HAS_COVARIANCE_INPUT:
        camera, robot = true_covariances(sim)
        res = bench.timed(
            AUTO_COV,
            lambda: calibrate(G, C, setup, camera_covariance=camera, robot_covariance=robot),  # type: ignore[call-arg]
        )
        if res is not None:
            out[AUTO_COV] = auto_outcome(res, X_true)
    for m in CLOSED_FORMS:
        res = bench.timed(m, lambda m=m: calibrate(G, C, setup, method=m))
        if res is None:
            continue
        out[m] = Outcome(*x_error(np.asarray(res.X), X_true))
        ref = bench.timed(
            f"{m}+LM", lambda res=res: refine(G, C, setup, np.asarray(res.X), np.asarray(res.Y), noise=PLAIN)
        )
        if ref is not None:
            out[f"{m}+LM"] = Outcome(*x_error(ref.X, X_true))
    return out


@dataclass
class Cell:
    """All sequences of one condition and setup."""

    outcomes: list[dict[str, Outcome]] = field(default_factory=list)
    bounds: list[tuple[float, float]] = field(default_factory=list)  # (E|α|², E|a|²) per sequence

    def errors(self, method: str) -> tuple[np.ndarray, np.ndarray]:
        rot = np.array([o[method].rotation for o in self.outcomes])
        tra = np.array([o[method].translation for o in self.outcomes])
        return rot, tra

    def ratio_se(self, baseline: str, metric: int) -> float:
        """Bootstrap standard error of auto's median over `baseline`'s (metric 0 rotation, 1 translation)."""
        if baseline not in BASELINES:
            return np.nan
        return ratio_se(self.errors(AUTO)[metric], self.errors(baseline)[metric])

    def sigmas(self, method: str) -> tuple[np.ndarray, np.ndarray]:
        rot = np.array([o[method].sigma_rotation for o in self.outcomes])
        tra = np.array([o[method].sigma_translation for o in self.outcomes])
        return rot, tra


def run_condition(bench: Bench, cond: Condition, setup: str, trials: int) -> Cell:
    cell = Cell()
    for k in range(trials):
        sim = simulate(setup, cond.n_poses, seed=cond.seed + SETUP_SEED[setup] + k, **cond.simulate_kwargs)
        camera, robot = true_covariances(sim)
        F = fisher_with_covariances(
            sim.X, sim.Y, sim.T_base_gripper_true, sim.T_camera_target_true, setup, camera, robot
        )
        cell.bounds.append(x_bound(F))
        cell.outcomes.append(run_sequence(bench, sim))
        if (k + 1) % 10 == 0 or k + 1 == trials:
            progress(f"  {cond.key} {SHORT[setup]}: {k + 1}/{trials}")
    return cell


# -- output -----------------------------------------------------------------------------------


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]

    def line(cells: list[str]) -> str:
        return "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)) + " |"

    return "\n".join([line(header), "|" + "|".join("-" * (w + 2) for w in widths) + "|", *map(line, rows)])


def fmt(x: float, digits: int = 3) -> str:
    return "n/a" if not np.isfinite(x) else f"{x:.{digits}g}"


def nanmedian(a: np.ndarray) -> float:
    return float(np.nanmedian(a)) if np.any(np.isfinite(a)) else np.nan


def progress(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def verdict(ok: bool) -> str:
    return "met" if ok else "NOT met"


def header_lines(argv_text: str) -> list[str]:
    import scipy

    try:
        import cv2

        cv = cv2.__version__
    except ImportError:
        cv = "not installed"
    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    return [
        f"{now}: python benchmarks/handeye_noise.py {argv_text}".rstrip(),
        f"dualquat {version('dualquat')} ({source_state()}), numpy {np.__version__}, scipy {scipy.__version__}, "
        f"OpenCV {cv}; Python {platform.python_version()}, {platform.machine()}, os.cpu_count() = {os.cpu_count()}",
    ]


def best_baseline(cell: Cell, metric: int) -> tuple[str, float]:
    """The baseline with the smallest median error (metric 0 rotation, 1 translation) and that median."""
    medians = {m: nanmedian(cell.errors(m)[metric]) for m in BASELINES}
    finite = {m: v for m, v in medians.items() if np.isfinite(v)}
    if not finite:
        return "n/a", np.nan
    name = min(finite, key=lambda m: finite[m])
    return name, finite[name]


def print_condition(cond: Condition, cells: dict[str, Cell], trials: int) -> None:
    print(f"\n### {cond.key}: {cond.title}\n")
    print(f"{trials} sequences per setup; median X error, rotation in millidegrees, translation in mm.\n")
    header = ["method"] + [f"{SHORT[s]} {q}" for s in SETUPS if s in cells for q in ("rot [mdeg]", "t [mm]")]
    rows = []
    for m in METHODS:
        row = [m]
        for s in SETUPS:
            if s not in cells:
                continue
            rot, tra = cells[s].errors(m)
            row += [fmt(1000 * np.degrees(nanmedian(rot))), fmt(1000 * nanmedian(tra))]
        rows.append(row)
    print(markdown_table(header, rows))


def ratio_se(a: np.ndarray, b: np.ndarray, resamples: int = 1000) -> float:
    """Bootstrap standard error of ``median(a) / median(b)`` over paired sequences (seeded)."""
    rng = np.random.default_rng(0)
    idx = rng.integers(len(a), size=(resamples, len(a)))
    ratios = np.nanmedian(a[idx], axis=1) / np.nanmedian(b[idx], axis=1)
    return float(np.std(ratios))


def summary(results: dict[str, dict[str, Cell]]) -> list[tuple[str, float, float]]:
    """The table of auto against the best baseline; returns (label, ratio rot, ratio t) per row."""
    print("\n## 3. auto against the best baseline (median X errors)\n")
    print(
        "The best baseline is the one of the 14 with the smallest median on these sequences (a choice that favours\n"
        "the baselines); ± is the bootstrap standard error of the ratio over the paired sequences.\n"
    )
    rows, ratios = [], []
    for cond in CONDITIONS:
        for setup, cell in results.get(cond.key, {}).items():
            a_rot, a_tra = (nanmedian(v) for v in cell.errors(AUTO))
            b_rot_name, b_rot = best_baseline(cell, 0)
            b_tra_name, b_tra = best_baseline(cell, 1)
            r_rot, r_tra = a_rot / b_rot, a_tra / b_tra
            ok = r_rot <= cond.target and r_tra <= cond.target
            ratios.append((f"{cond.key} {SHORT[setup]}", r_rot, r_tra))
            rows.append(
                [
                    f"{cond.key} {SHORT[setup]}",
                    fmt(1000 * np.degrees(a_rot)),
                    f"{fmt(1000 * np.degrees(b_rot))} ({b_rot_name})",
                    f"{r_rot:.2f} ± {cell.ratio_se(b_rot_name, 0):.2f}",
                    fmt(1000 * a_tra),
                    f"{fmt(1000 * b_tra)} ({b_tra_name})",
                    f"{r_tra:.2f} ± {cell.ratio_se(b_tra_name, 1):.2f}",
                    f"<= {cond.target:g}",
                    verdict(ok),
                ]
            )
    header = [
        "condition",
        "auto rot [mdeg]",
        "best baseline rot",
        "auto/best rot",
        "auto t [mm]",
        "best baseline t",
        "auto/best t",
        "target",
        "",
    ]
    print(markdown_table(header, rows))
    return ratios


def bound_table(results: dict[str, dict[str, Cell]]) -> None:
    print("\n## 4. Cramér-Rao bound with the true per-pose covariances; reported 1-sigma against the observed error\n")
    print(
        "CRB: RMS of the bound over the sequences (sqrt of the mean of tr Cov(α), tr Cov(a)).  MSE/CRB: mean squared\n"
        "X error over the mean bound.  sigma/obs: RMS of the reported X sigma (sqrt trace) over the observed RMS\n"
        "error.\n"
        "The DH-error conditions carry a systematic error the bound (joint noise only) does not cover.\n"
    )
    rows = []
    for cond in CONDITIONS:
        for setup, cell in results.get(cond.key, {}).items():
            b = np.array(cell.bounds)
            crb_rot, crb_tra = b[:, 0].mean(), b[:, 1].mean()
            row = [f"{cond.key} {SHORT[setup]}", fmt(1000 * np.degrees(np.sqrt(crb_rot))), fmt(1000 * np.sqrt(crb_tra))]
            for m in (AUTO, AUTO_COV):
                rot, tra = cell.errors(m)
                s_rot, s_tra = cell.sigmas(m)
                mse = (np.nanmean(rot**2), np.nanmean(tra**2)) if np.any(np.isfinite(rot)) else (np.nan, np.nan)
                obs = np.sqrt(mse)
                rep = (
                    (np.sqrt(np.nanmean(s_rot**2)), np.sqrt(np.nanmean(s_tra**2)))
                    if np.any(np.isfinite(s_rot))
                    else (np.nan, np.nan)
                )
                row += [fmt(mse[0] / crb_rot), fmt(mse[1] / crb_tra), fmt(rep[0] / obs[0]), fmt(rep[1] / obs[1])]
            rows.append(row)
    header = ["condition", "CRB rot [mdeg]", "CRB t [mm]"]
    for m in (AUTO, AUTO_COV):
        header += [f"{m} MSE/CRB rot", f"{m} MSE/CRB t", f"{m} sigma/obs rot", f"{m} sigma/obs t"]
    print(markdown_table(header, rows))
    pnp = results.get("pnp", {})
    print("\ntargets (auto+Σ on pnp):")
    if not HAS_COVARIANCE_INPUT:
        print("  n/a: calibrate() has no `camera_covariance` / `robot_covariance` keyword in this tree")
        return
    for setup, cell in pnp.items():
        b = np.array(cell.bounds)
        rot, tra = cell.errors(AUTO_COV)
        s_rot, s_tra = cell.sigmas(AUTO_COV)
        ratio = max(np.nanmean(rot**2) / b[:, 0].mean(), np.nanmean(tra**2) / b[:, 1].mean())
        spread = [np.sqrt(np.nanmean(s**2) / np.nanmean(e**2)) for s, e in ((s_rot, rot), (s_tra, tra))]
        print(f"  {SHORT[setup]}: MSE/CRB at most 1.1 (worst of rot, t: {ratio:.2f})   {verdict(ratio <= 1.1)}")
        worst = max(abs(v - 1) for v in spread)
        print(
            f"  {SHORT[setup]}: reported sigma within 20 % of the observed RMS (worst {worst:.0%})"
            f"   {verdict(worst <= 0.2)}"
        )


def camodocal() -> None:
    """Part 5 of handeye_accuracy.py for the camodocal pairs, and auto's noise model and levels."""
    import handeye_accuracy as acc

    print("\n## 5. camodocal (as part 5 of benchmarks/handeye_accuracy.py)\n")
    runner = acc.Runner()
    acc.part5_camodocal(runner)
    try:
        G, C = acc.load_camodocal()
    except (OSError, AttributeError, KeyError) as exc:
        print(f"camodocal pairs not readable: {exc}")
        return
    res = calibrate(G, C, "eye-to-hand")
    model = getattr(res, "noise_model", None)
    noise = res.noise
    print(f"\nauto's noise model: {model if model is not None else 'isotropic per side (the only model in this tree)'}")
    if noise is not None:
        print(
            f"auto's fitted levels: camera rotation {np.degrees(noise.camera_rotation):.4f} deg, robot rotation "
            f"{np.degrees(noise.robot_rotation):.4f} deg, translation {1000 * noise.translation:.3f} mm (per axis)"
        )


# -- main ----------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--trials", type=int, default=50, help="sequences per condition and setup (default 50)")
    parser.add_argument("--quick", action="store_true", help="smoke run: 4 sequences per condition and setup")
    parser.add_argument(
        "--conditions",
        nargs="+",
        choices=[c.key for c in CONDITIONS],
        default=[c.key for c in CONDITIONS],
        metavar="C",
        help="run only these conditions (default all: " + ", ".join(c.key for c in CONDITIONS) + ")",
    )
    parser.add_argument("--no-camodocal", action="store_true", help="skip part 5 (camodocal)")
    args = parser.parse_args(argv)
    trials = 4 if args.quick else max(1, args.trials)
    start = time.perf_counter()
    for line in header_lines(" ".join(sys.argv[1:] if argv is None else argv)):
        print(line)
    print(f"sequences: {trials} per condition and setup (seeds fixed); conditions: {', '.join(args.conditions)}")
    print(
        "auto+Σ: "
        + ("calibrate(..., camera_covariance=, robot_covariance=)" if HAS_COVARIANCE_INPUT else "n/a (no keyword)")
    )

    print("\n## 0. Self-check\n")
    print(
        "Fisher information with per-pose covariances (this script) against the model's isotropic one, "
        f"on isotropic covariances: max relative difference {check_fisher_helper():.1e}"
    )

    print("\n## 1. Conditions\n")
    print(
        markdown_table(
            ["key", "poses", "what", "auto/best target"],
            [[c.key, str(c.n_poses), c.title, f"<= {c.target:g}"] for c in CONDITIONS],
        )
    )

    bench = Bench()
    results: dict[str, dict[str, Cell]] = {}
    print("\n## 2. Median X errors per condition")
    for cond in CONDITIONS:
        if cond.key not in args.conditions:
            continue
        results[cond.key] = {setup: run_condition(bench, cond, setup, trials) for setup in SETUPS}
        print_condition(cond, results[cond.key], trials)
    ratios = summary(results)
    print("\ntargets:")
    for cond in CONDITIONS:
        for label, r_rot, r_tra in ratios:
            if label.startswith(cond.key + " "):
                worst = max(r_rot, r_tra)
                print(
                    f"  {label}: auto / best baseline at most {cond.target:g} (worst of rot, t: {worst:.2f})"
                    f"   {verdict(worst <= cond.target)}"
                )
    bound_table(results)
    if not args.no_camodocal:
        camodocal()
    print("\n## Notes\n")
    if bench.failures:
        print("- failed runs (shown as missing): " + ", ".join(f"{k} {v}" for k, v in bench.failures.items()))
    else:
        print("- no method failed on any sequence")
    print("- solver time over the whole run: " + ", ".join(f"{k} {v:.1f} s" for k, v in bench.seconds.items()))
    print(f"- wall time {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
