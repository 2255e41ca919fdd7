"""The ``dualquat`` command: argument parsing and wiring only.

Subcommands: ``calibrate`` (hand-eye calibration from pose files, from ROS bags with
``--bag``, or from images of a target with ``--images``), ``plan`` (which robot poses to
record next), ``detect`` (camera poses and their covariances from images), ``convert``
(between pose-file formats, units and directions), ``simulate`` (example data with known
truth), ``bag-info`` (what a ROS bag holds) and ``export`` (a result as ROS launch-file
material).  Expected errors print one line on stderr and exit non-zero: 2 for usage, 3
for bad input data, 4 for degenerate or ill-conditioned motions; a traceback only with
``--debug``.  Heavy modules are imported inside the commands, so that ``dualquat --help``
is fast.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Any

__all__ = ["main"]

EXIT_OK, EXIT_USAGE, EXIT_DATA, EXIT_DEGENERATE = 0, 2, 3, 4
_SETUPS = ("eye-in-hand", "eye-to-hand")
_ROBOT_NOISE, _CAMERA_NOISE = (0.001, 0.001), (0.002, 0.005)  # simulate's defaults: rad, m


class _Usage(Exception):
    """A usage error found after parsing (e.g. a wrong number of pose files)."""


def _progress(message: str) -> None:
    """One line of progress on stderr, only when it is a terminal."""
    if sys.stderr.isatty():
        print(f"… {message}", file=sys.stderr, flush=True)


class _ProgressBar:
    """A one-line progress bar on stderr (only when it is a terminal): ``sampling [####    ]  50%``."""

    def __init__(self) -> None:
        self.enabled = sys.stderr.isatty()
        self.stage = ""

    def __call__(self, stage: str, fraction: float) -> None:
        if not self.enabled:
            return
        if stage != self.stage and self.stage:
            sys.stderr.write("\n")
        self.stage = stage
        done = int(24 * min(max(fraction, 0.0), 1.0))
        sys.stderr.write(f"\r{stage:<9} [{'#' * done}{' ' * (24 - done)}] {100 * min(fraction, 1.0):3.0f}%")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled and self.stage:
            sys.stderr.write("\n")
            sys.stderr.flush()


@contextmanager
def _all_or_none(paths: Sequence[str | Path]) -> Iterator[None]:
    """Writes to `paths` inside the block take effect together or not at all.

    Each file is still written atomically by the io layer; if one fails, the files
    written before it are removed again (or restored, where they replaced one).
    """
    import shutil
    import tempfile

    backups: dict[Path, Path | None] = {}
    for p in map(Path, paths):
        if p.exists():
            fd, name = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".bak", dir=p.resolve().parent)
            os.close(fd)
            shutil.copy2(p, name)
            backups[p] = Path(name)
        else:
            backups[p] = None
    try:
        yield
    except BaseException:
        for p, backup in backups.items():
            with suppress(OSError):
                if backup is None:
                    p.unlink(missing_ok=True)
                else:
                    os.replace(backup, p)
        raise
    finally:
        for backup in backups.values():
            if backup is not None:
                with suppress(OSError):
                    backup.unlink(missing_ok=True)


def _tolerance(text: str) -> float:
    """The value of ``--tolerance``: a number from 0 to 0.1 (argparse reports a bad one, exit 2)."""
    from ._repair import check_tolerance

    try:
        return check_tolerance(float(text), "--tolerance")
    except (ValueError, OverflowError):
        raise argparse.ArgumentTypeError(f"expected a number from 0 to 0.1, got {text!r}") from None


_TOLERANCE_HELP = (
    "largest rotation defect accepted, max|R^T R - I| and |det R - 1| (or | |q|^2 - 1 |), from 0 to 0.1; "
    "poses within it are replaced by the nearest rotation and counted (default: 1e-3, enough for "
    "matrices printed with 4 or more significant digits)"
)
_DEBUG_HELP = "show the traceback of an error (for bug reports)"
_SETUP_HELP = "eye-in-hand: camera on the gripper; eye-to-hand: camera fixed, target on the gripper"


def _parser() -> argparse.ArgumentParser:
    from ._repair import INPUT_TOL
    from ._version import __version__
    from .handeye import METHODS
    from .io import FORMATS

    p = argparse.ArgumentParser(
        prog="dualquat",
        description="Hand-eye calibration and pose-file tools built on dual quaternions.",
    )
    p.add_argument("--version", action="version", version=f"dualquat {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    c = sub.add_parser(
        "calibrate",
        help="hand-eye calibration from robot and camera pose files",
        description="Calibrate the camera-robot transform from paired robot and camera poses. "
        "eye-in-hand: camera on the gripper, target fixed (X = T_gripper_camera, Y = T_base_target); "
        "eye-to-hand: camera fixed, target on the gripper (X = T_base_camera, Y = T_gripper_target).",
    )
    c.add_argument(
        "poses", nargs="*", metavar="POSES", help="ROBOT_POSES CAMERA_POSES (T_base_gripper, T_camera_target)"
    )
    c.add_argument(
        "--pairs",
        metavar="FILE",
        help="one file holding both sides (MoveIt JSON, camodocal YAML, or industrial_calibration's image + pose file)",
    )
    c.add_argument(
        "--images",
        metavar="DIR_OR_GLOB",
        help="calibrate from images of the target: a folder or a glob pattern, paired with ROBOT_POSES in "
        "file-name order or by an `image` column of the robot CSV",
    )
    c.add_argument("--board", metavar="BOARD.yaml", help="the target's board file (with --images)")
    c.add_argument(
        "--intrinsics", metavar="CAMERA.yaml", help="camera intrinsics (default: calibrated from the images)"
    )
    c.add_argument("--refine-intrinsics", action="store_true", help="refine given intrinsics with X and Y")
    c.add_argument("--setup", required=True, choices=_SETUPS, help=_SETUP_HELP)
    c.add_argument("--method", default="auto", choices=METHODS, help="solver (default: auto)")
    c.add_argument("-o", "--output", metavar="FILE", help="write the result (.json, .yaml or .yml)")
    c.add_argument("--report", metavar="FILE", help="write a self-contained HTML report")
    formats = ", ".join(FORMATS)
    c.add_argument(
        "--format",
        default="auto",
        metavar="FORMAT",
        help=f"format of the pose files: auto (from the content, the default) or one of {formats}",
    )
    c.add_argument("--robot-format", metavar="FORMAT", help="format of the robot pose file (as --format)")
    c.add_argument("--camera-format", metavar="FORMAT", help="format of the camera pose file (as --format)")
    c.add_argument(
        "--units", default="m", choices=("m", "mm"), help="length unit of the files and of the result (default: m)"
    )
    c.add_argument(
        "--robot-units", choices=("m", "mm"), help="length unit of the robot file, if not --units (converted)"
    )
    c.add_argument(
        "--camera-units", choices=("m", "mm"), help="length unit of the camera file, if not --units (converted)"
    )
    c.add_argument("--invert-robot", action="store_true", help="the robot file stores T_gripper_base")
    c.add_argument("--invert-camera", action="store_true", help="the camera file stores T_target_camera")
    c.add_argument(
        "--planar",
        action="store_true",
        help="the robot turns about one axis only (SCARA, planar robot): solve everything but X's translation "
        "along that axis, which is held at --fixed-z (default 0)",
    )
    c.add_argument(
        "--fixed-z",
        type=float,
        metavar="Z",
        help="with --planar: X's known translation along the rotation axis, in --units",
    )
    c.add_argument(
        "--camera-covariance",
        metavar="FILE",
        help="per-pose covariances of the camera poses, one 6 x 6 per pose in order (JSON as dualquat detect "
        "writes it, or .npz with an array 'covariance'), of (dw, dt) with R -> R Exp(dw) and t -> t + dt",
    )
    c.add_argument(
        "--robot-covariance", metavar="FILE", help="per-pose covariances of the robot poses (as --camera-covariance)"
    )
    c.add_argument(
        "--covariance-scale",
        default="1",
        metavar="estimate|FACTOR",
        help="a factor on the given covariances (default 1), or 'estimate' to estimate it from the data",
    )
    c.add_argument(
        "--accept-poor-fit",
        action="store_true",
        help="write the result even when the data fit far better under another convention (exit 0, not 3)",
    )
    c.add_argument("--seed", type=int, default=0, help="seed of the robust sampling (default: 0)")
    c.add_argument(
        "--time-offset",
        metavar="auto|SECONDS",
        help="the files are timestamped streams on different clocks (TUM, ETH, CSV with a time column): "
        "pair them by time, with this offset (camera clock minus robot clock) or one estimated from the data; "
        "with --bag the default is auto (0 with --stations auto)",
    )
    c.add_argument(
        "--camera-scale",
        metavar="estimate|VALUE",
        help="the camera's translations are known only up to scale (monocular SLAM, structure from motion, a target "
        "of unknown size): estimate the factor s with X and Y, or give it (t_camera_metric = s * t_camera_file; "
        "a camera file at half the robot's scale has s = 2)",
    )
    b = c.add_argument_group('from ROS bags (pip install "dualquat[ros]")')
    b.add_argument(
        "--bag",
        action="append",
        metavar="FILE",
        help="a ROS 1 .bag, a ROS 2 bag directory, or a .mcap / .db3 file (repeat for several bags)",
    )
    b.add_argument(
        "--robot-frames", nargs=2, metavar=("BASE", "TOOL"), help="the robot's base frame and its tool (flange) frame"
    )
    b.add_argument(
        "--camera-frames",
        nargs=2,
        metavar=("CAMERA", "TARGET"),
        help="the camera frame and the target's frame (a PoseStamped topic /x/pose is the frame x/pose)",
    )
    b.add_argument("--start", type=float, metavar="T", help="skip what was recorded in the first T seconds")
    b.add_argument("--end", type=float, metavar="T", help="stop at T seconds from the recording start")
    b.add_argument(
        "--stations",
        choices=("auto",),
        help="calibrate from the stations where the robot rested and the camera held still "
        "(the time offset then defaults to 0)",
    )
    c.add_argument("--tolerance", type=_tolerance, default=INPUT_TOL, metavar="TOL", help=_TOLERANCE_HELP)
    c.add_argument("--debug", action="store_true", help=_DEBUG_HELP)

    d = sub.add_parser(
        "detect",
        help="camera poses (and their covariances) from images of the target",
        description="Detect the target in every image, solve PnP and write T_camera_target per image as a CSV "
        "pose file with an image column, and the poses' 6 x 6 covariances as JSON, for the pose-based path.",
    )
    d.add_argument("--images", required=True, metavar="DIR_OR_GLOB", help="the images: a folder or a glob pattern")
    d.add_argument("--board", required=True, metavar="BOARD.yaml", help="the target's board file (YAML or JSON)")
    d.add_argument(
        "--intrinsics", metavar="CAMERA.yaml", help="camera intrinsics (default: calibrated from the images)"
    )
    d.add_argument(
        "-o", "--output", required=True, metavar="camera_poses.csv", help="the camera pose file to write (CSV)"
    )
    d.add_argument(
        "--covariance",
        metavar="FILE.json",
        help="where to write the covariances (default: OUTPUT with .covariance.json)",
    )
    d.add_argument(
        "--pixel-noise", type=float, metavar="PX", help="pixel noise of the covariances (default: estimated)"
    )
    d.add_argument("--units", default="m", choices=("m", "mm"), help="length unit of the board file (default: m)")
    d.add_argument("--overwrite", action="store_true", help="replace existing output files")
    d.add_argument("--debug", action="store_true", help=_DEBUG_HELP)

    v = sub.add_parser("convert", help="convert a pose file to another format, unit or direction")
    v.add_argument("input", metavar="IN", help="the pose file to read")
    v.add_argument(
        "output", metavar="OUT", help="the pose file to write (never IN; an existing one only with --overwrite)"
    )
    v.add_argument(
        "--from-format",
        default="auto",
        metavar="FORMAT",
        help=f"format of IN: auto (from the content, the default) or one of {formats}",
    )
    writable = ", ".join(f for f in FORMATS if f != "eth")
    v.add_argument(
        "--to-format",
        default="auto",
        metavar="FORMAT",
        help=f"format of OUT: auto (from its extension, the default) or one of {writable}",
    )
    v.add_argument("--units", default="m", choices=("m", "mm"), help="length unit of IN (default: m)")
    v.add_argument("--to-units", choices=("m", "mm"), help="length unit of OUT (default: that of IN)")
    v.add_argument("--invert", action="store_true", help="invert every transform (single-series files)")
    v.add_argument("--invert-robot", action="store_true", help="invert the robot side (pair files)")
    v.add_argument("--invert-camera", action="store_true", help="invert the camera side (pair files)")
    v.add_argument("--overwrite", action="store_true", help="replace OUT if it exists")
    v.add_argument("--tolerance", type=_tolerance, default=INPUT_TOL, metavar="TOL", help=_TOLERANCE_HELP)
    v.add_argument("--debug", action="store_true", help=_DEBUG_HELP)

    s = sub.add_parser("simulate", help="write simulated pose files with known truth")
    s.add_argument("out_dir", metavar="OUT_DIR", help="folder for robot_poses, camera_poses and truth.json")
    s.add_argument("--setup", required=True, choices=_SETUPS, help=_SETUP_HELP)
    s.add_argument("--poses", type=int, default=20, help="number of stations (default: 20)")
    noise_options = (
        (
            "--noise",
            "the same noise on both sides: rotation (rad) and translation (m) standard deviations "
            "(not with --robot-noise or --camera-noise)",
        ),
        ("--robot-noise", f"noise of the robot poses, rad and m (default: {' '.join(map(str, _ROBOT_NOISE))})"),
        ("--camera-noise", f"noise of the camera poses, rad and m (default: {' '.join(map(str, _CAMERA_NOISE))})"),
    )
    for option, text in noise_options:
        s.add_argument(option, type=float, nargs=2, metavar=("ROT", "TRANS"), help=text)
    s.add_argument("--outliers", type=float, default=0.0, metavar="FRACTION", help="fraction of gross errors")
    s.add_argument(
        "--camera-scale",
        type=float,
        default=1.0,
        metavar="S",
        help="write the camera translations divided by S, as a trajectory up to scale (t_metric = S * t_file; "
        "default 1)",
    )
    s.add_argument("--units", default="m", choices=("m", "mm"), help="length unit of the files (default: m)")
    s.add_argument("--format", default="csv", choices=("csv", "tum", "json"), help="pose file format (default: csv)")
    s.add_argument("--seed", type=int, default=0, help="seed of the simulation (default: 0)")
    s.add_argument("--overwrite", action="store_true", help="replace existing files in OUT_DIR")
    s.add_argument("--debug", action="store_true", help=_DEBUG_HELP)

    i = sub.add_parser("bag-info", help="list the topics, frames, rates and time spans of ROS bags")
    i.add_argument(
        "bags", nargs="+", metavar="FILE", help="a ROS 1 .bag, a ROS 2 bag directory, or a .mcap / .db3 file"
    )
    i.add_argument("--debug", action="store_true", help=_DEBUG_HELP)

    from .io.ros.export import EXPORT_FORMATS

    e = sub.add_parser("export", help="write a calibration result for ROS (static transform, URDF, easy_handeye)")
    e.add_argument("result", metavar="RESULT", help="a result file written by calibrate -o (.json, .yaml or .yml)")
    e.add_argument("--to", required=True, choices=EXPORT_FORMATS, help="what to write")
    e.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of printing")
    e.add_argument("--parent-frame", metavar="F", help="the ROS parent frame of X (default: from the result)")
    e.add_argument("--child-frame", metavar="F", help="the ROS child frame of X (default: from the result)")
    e.add_argument("--overwrite", action="store_true", help="replace FILE if it exists")
    e.add_argument("--debug", action="store_true", help=_DEBUG_HELP)

    _plan_parser(sub)
    return p


def _plan_parser(sub: Any) -> None:
    q = sub.add_parser(
        "plan",
        help="which robot poses to record next, and how many are needed",
        description="Choose the next robot poses that shrink the predicted uncertainty of X most, from candidate "
        "poses (a file of T_base_gripper the robot can reach, or generated around a pose), given the poses already "
        "recorded. Prints the predicted 1-sigma of X after each; writes the poses in order.",
    )
    q.add_argument("--setup", required=True, choices=_SETUPS, help=_SETUP_HELP)
    source = q.add_mutually_exclusive_group(required=True)
    source.add_argument("--candidates", metavar="FILE", help="candidate robot poses T_base_gripper")
    source.add_argument(
        "--around",
        metavar="POSE_FILE",
        help="generate candidates around one pose: eye-in-hand the target T_base_target (a guess of Y), "
        "eye-to-hand the camera T_base_camera (a guess of X)",
    )
    q.add_argument("--poses", type=int, required=True, metavar="N", help="how many poses to plan")
    q.add_argument("--recorded", nargs=2, metavar=("ROBOT", "CAMERA"), help="the poses recorded so far")
    q.add_argument(
        "--x-guess", metavar="POSE_FILE", help="a guess of X: eye-in-hand T_gripper_camera, eye-to-hand T_base_camera"
    )
    q.add_argument(
        "--y-guess", metavar="POSE_FILE", help="a guess of Y: eye-in-hand T_base_target, eye-to-hand T_gripper_target"
    )
    q.add_argument("--tolerance", metavar="ROT,TRANS", help="wanted X 1-sigma, with units, e.g. 0.1deg,0.5mm")
    q.add_argument("--criterion", default="A", choices=("A", "D"), help="A-optimal (default) or D-optimal")
    q.add_argument("--robot-noise", type=float, nargs=2, metavar=("ROT", "TRANS"), help="rad and m, per axis")
    q.add_argument("--camera-noise", type=float, nargs=2, metavar=("ROT", "TRANS"), help="rad and m, per axis")
    q.add_argument("--units", default="m", choices=("m", "mm"), help="length unit of every file (default: m)")
    q.add_argument("--format", default="auto", help="format of the pose files (default: from the content)")
    view = q.add_argument_group("visibility (all three of --intrinsics, --image-size, --board-size)")
    view.add_argument("--intrinsics", metavar="FX,FY,CX,CY", help="the camera matrix, pixels")
    view.add_argument("--image-size", metavar="W,H", help="pixels")
    view.add_argument("--board-size", metavar="W,H", help="the board along the target's x and y (in --units)")
    view.add_argument("--board-origin", metavar="X0,Y0", default="0,0", help="its corner of least x, y (default 0,0)")
    view.add_argument(
        "--board-face", default="+z", choices=("+z", "-z"), help="the side the camera sees (OpenCV boards: -z)"
    )
    view.add_argument("--max-obliquity", type=float, default=60.0, metavar="DEG", help="default: 60")
    view.add_argument(
        "--distance", metavar="NEAR,FAR", help="camera to board centre (in --units); also what --around draws"
    )
    gen = q.add_argument_group("generated candidates (--around)")
    gen.add_argument("--count", type=int, default=2000, help="how many (default: 2000)")
    gen.add_argument(
        "--cone",
        metavar="MIN,MAX",
        default="0,45",
        help="eye-in-hand: view directions from the board normal, degrees (default 0,45)",
    )
    gen.add_argument("--roll", metavar="MIN,MAX", default="-45,45", help="roll about the line of sight, degrees")
    gen.add_argument("--half-angle", type=float, default=20.0, metavar="DEG", help="eye-to-hand: view cone")
    gen.add_argument("--tilt", type=float, default=40.0, metavar="DEG", help="eye-to-hand: board tilt")
    gen.add_argument("--seed", type=int, default=0, help="seed of the generated candidates (default: 0)")
    q.add_argument("-o", "--output", metavar="FILE", help="write the planned poses (.csv, .json, .yml)")
    q.add_argument("--report", metavar="FILE", help="write an HTML page with the plan in 3D")
    q.add_argument("--debug", action="store_true", help=_DEBUG_HELP)


# -- calibrate ---------------------------------------------------------------------------


def _read_sides(args: argparse.Namespace) -> tuple[Any, Any, list[str]]:
    from . import io

    if args.pairs:
        if args.poses:
            raise _Usage("give either --pairs FILE or ROBOT_POSES CAMERA_POSES, not both")
        robot, camera = io.read_pose_pairs(
            args.pairs,
            args.format,
            unit=args.units,
            invert_robot=args.invert_robot,
            invert_camera=args.invert_camera,
            tol=args.tolerance,
        )
        # One file, one unit as read: a side in another unit is relabelled, then converted.
        robot = robot.replace(unit=args.robot_units or args.units).to_unit(args.units)
        camera = camera.replace(unit=args.camera_units or args.units).to_unit(args.units)
        return robot, camera, [args.pairs]
    if len(args.poses) != 2:
        raise _Usage(f"expected ROBOT_POSES CAMERA_POSES (or --pairs FILE), got {len(args.poses)} file(s)")
    robot_path, camera_path = args.poses
    options = {"to_unit": args.units, "tol": args.tolerance}
    robot = io.read_poses(
        robot_path,
        args.robot_format or args.format,
        invert=args.invert_robot,
        unit=args.robot_units or args.units,
        **options,
    )
    camera = io.read_poses(
        camera_path,
        args.camera_format or args.format,
        invert=args.invert_camera,
        unit=args.camera_units or args.units,
        **options,
    )
    return robot, camera, [robot_path, camera_path]


def _planar_options(args: argparse.Namespace) -> dict[str, Any]:
    """``planar`` and ``fixed_z`` for the library, when given (``--fixed-z`` needs ``--planar``)."""
    if args.fixed_z is not None and not args.planar:
        raise _Usage("--fixed-z (X's translation along the single rotation axis) needs --planar")
    return {"planar": True, "fixed_z": args.fixed_z} if args.planar else {}


def _covariance_options(args: argparse.Namespace, n: int) -> dict[str, Any]:
    """Per-pose covariances read from ``--camera-covariance`` / ``--robot-covariance``, and their scale."""
    from .io import read_pose_covariances

    out: dict[str, Any] = {}
    for side in ("camera", "robot"):
        path = getattr(args, f"{side}_covariance")
        if path:
            out[f"{side}_covariance"] = read_pose_covariances(path, to_unit=args.units, n_poses=n)
    scale = args.covariance_scale.strip().lower()
    if scale != "1":
        if not out:
            raise _Usage("--covariance-scale needs --camera-covariance or --robot-covariance")
        if scale != "estimate":
            try:
                out["covariance_scale"] = float(scale)
            except ValueError:
                raise _Usage(
                    f"--covariance-scale expects 'estimate' or a number, got {args.covariance_scale!r}"
                ) from None
        else:
            out["covariance_scale"] = "estimate"
    return out


def _spell_fix(args: argparse.Namespace) -> Any:
    """The command-line options of a convention fix, given the options this run already has."""

    def spell(fix: Any) -> list[str]:
        out = []
        for side, inverted in (("robot", fix.invert_robot), ("camera", fix.invert_camera)):
            if inverted:
                given = getattr(args, f"invert_{side}")
                out.append(f"without --invert-{side}" if given else f"--invert-{side}")
        if fix.setup != args.setup:
            out.append(f"--setup {fix.setup}")
        if fix.robot_scale != 1.0:
            robot_unit = args.robot_units or args.units
            camera_unit = args.camera_units or args.units
            # robot_scale < 1: the robot's numbers are 1000x too large against the camera's.
            if fix.robot_scale < 1:
                out.append("--robot-units mm" if robot_unit == "m" else "--camera-units m")
            else:
                out.append("--camera-units mm" if camera_unit == "m" else "--robot-units m")
        return out

    return spell


def _fmt(x: float, digits: int = 6) -> str:
    return f"{x:.{digits}g}"


def _summary(result: Any, unit: str) -> str:
    import numpy as np

    from .handeye.export import _FRAME_MEANING

    lines = [f"hand-eye calibration: {result.setup}, method {result.method}"]
    n = len(result.inliers)
    out = [int(i) for i in (~result.inliers).nonzero()[0]]
    lines.append(f"poses: {n}, inliers: {n - len(out)}" + (f", outliers: {out}" if out else ", no outliers"))
    for name, T, frame, sigma in (
        ("X", result.X, result.X_frame, result.X_sigma),
        ("Y", result.Y, result.Y_frame, result.Y_sigma),
    ):
        if T is None:
            continue
        q = result.X_dq if name == "X" else result.Y_dq
        qa = [float(v) for v in np.asarray(q)[:4]]
        lines.append(f"{name} = {frame} ({_FRAME_MEANING.get(frame, '')})")
        lines.append(f"  translation (x, y, z)        {' '.join(_fmt(v) for v in T[:3, 3])} {unit}")
        lines.append(f"  quaternion (qw, qx, qy, qz)  {' '.join(_fmt(v) for v in qa)}")
        if sigma is not None:
            lines.append(f"  1-sigma error                {sigma.rotation_deg:.3g} deg, {sigma.translation:.3g} {unit}")
        lines.append("  matrix")
        lines.extend("    " + " ".join(f"{v: .6f}" for v in row) for row in T)
    if result.camera_scale is not None:
        sigma = result.camera_scale_sigma
        how = "given" if sigma == 0.0 else ("estimated, closed form" if sigma is None else "estimated")
        lines.append(
            f"camera scale s = {_fmt(result.camera_scale)}"
            + (f" ± {sigma:.3g}" if sigma else "")
            + f" ({how}; t_camera_metric = s * t_camera_file)"
        )
    if result.time_offset is not None:
        lines.append(
            f"time offset (camera clock minus robot clock): {1e3 * result.time_offset:.3f} ms"
            + (f" ± {1e3 * result.time_offset_sigma:.3f} ms" if result.time_offset_sigma else " (given)")
        )
    inl = result.inliers
    rot = float(np.sqrt(np.mean(result.residual_rotation_deg[inl] ** 2)))
    tra = float(np.sqrt(np.mean(result.residual_translation[inl] ** 2)))
    lines.append(f"residuals (RMS over the inliers): {rot:.3g} deg, {tra:.3g} {unit}")
    if result.noise is not None:
        nz = result.noise
        rot = float(np.degrees(np.hypot(nz.camera_rotation, nz.robot_rotation)))
        estimated_scale = result.camera_scale is not None and result.camera_scale_sigma not in (None, 0.0)
        noise_unit = "(the camera file's unit)" if estimated_scale else unit
        lines.append(
            f"estimated pose noise (per axis, robot and camera combined): rotation {rot:.3g} deg, "
            f"translation {nz.translation:.3g} {noise_unit}"
        )
    if result.noise_model is not None:
        lines.append(f"noise model (per axis): {result.noise_model.describe(unit)}")
    if result.repairs is not None and result.repairs.any:
        lines.append(str(result.repairs))
    info = result.images
    if info is not None:
        lines.extend(_image_lines(result, info))
    for w in (*result.warnings, *result.diagnostics.warnings):
        lines.append(f"warning: {w}")
    if info is not None:
        lines.extend(f"warning: {w}" for w in info.warnings)
    return "\n".join(lines)


def _image_lines(result: Any, info: Any) -> list[str]:
    import numpy as np

    used = info.used
    lines = [
        f"images: {len(used)}, used: {int(used.sum())}"
        + (f", not used: {[int(k) for k in np.flatnonzero(~used)]}" if (~used).any() else ""),
    ]
    for k in np.flatnonzero(~used):
        lines.append(f"  image {k} ({info.names[k]}): {info.status[k]}")
    rms = result.reprojection_rms[used]
    lines.append(
        f"reprojection RMS (used images): {float(np.sqrt(np.mean(rms**2))):.3g} px, "
        f"largest {float(rms.max()):.3g} px; estimated pixel noise {result.pixel_noise:.3g} px"
    )
    cam = info.camera
    lines.append(
        f"intrinsics ({info.intrinsics_source}): fx {cam.fx:.6g}, fy {cam.fy:.6g}, cx {cam.cx:.6g}, cy {cam.cy:.6g}"
        + (", distortion " + " ".join(f"{v:.4g}" for v in cam.distortion) if cam.distortion.size else "")
    )
    known = info.X_sigma_known_intrinsics
    share = info.intrinsics_share(result.X_sigma)
    if known is not None and share is not None:
        share_r, share_t = share
        lines.append(
            f"the intrinsics cause {100 * share_r:.0f} % of X's rotation variance and {100 * share_t:.0f} % of its "
            f"translation variance (1-sigma with known intrinsics: {known.rotation_deg:.3g} deg, "
            f"{known.translation:.3g})"
        )
    return lines


def _check_outputs(args: argparse.Namespace, inputs: list[str]) -> None:
    """Refuse bad output paths before any work: nothing is written when one of them is wrong."""
    from .io._atomic import check_writable

    outputs = [p for p in (args.output, args.report) if p]
    if args.output and Path(args.output).suffix.lower() not in (".json", ".yaml", ".yml"):
        raise _Usage(f"the result file must end in .json, .yaml or .yml, got {args.output!r}")
    if args.output and args.report and Path(args.output).resolve() == Path(args.report).resolve():
        raise _Usage(f"-o and --report name the same file {args.output!r}")
    for path in outputs:
        if not Path(path).resolve().parent.is_dir():
            raise _Usage(f"the folder of {path!r} does not exist")
        check_writable(path, overwrite=True, protect=tuple(inputs))


def _io_error(path: str, problem: str) -> Exception:
    """A one-line data error about `path` (a PoseFileError)."""
    from .errors import PoseFileError

    return PoseFileError(path, None, problem)


def _image_inputs(args: argparse.Namespace) -> tuple[Any, list[Any], Any, Any, list[str]]:
    """Robot poses, image paths, board and intrinsics of ``calibrate --images`` / ``--pairs OBSERVATIONS``."""
    from . import io
    from .handeye.images import read_board, read_intrinsics
    from .handeye.images.observations import read_observations
    from .handeye.images.poses import list_images, pair_images

    board = read_board(args.board) if args.board else None
    intrinsics = read_intrinsics(args.intrinsics) if args.intrinsics else None
    if args.pairs:
        if args.poses or args.images:
            raise _Usage("give either --pairs FILE or ROBOT_POSES --images ..., not both")
        ob = read_observations(args.pairs, unit=args.units)
        if ob.setup is not None and ob.setup != args.setup:
            raise _Usage(
                f"{args.pairs} says static_camera: {str(ob.static_camera).lower()} ({ob.setup}), not {args.setup}"
            )
        board = board or ob.board
        intrinsics = intrinsics or ob.intrinsics
        robot, images, inputs = ob.robot, list(ob.images), [args.pairs]
    else:
        if len(args.poses) != 1:
            raise _Usage(f"with --images give one robot pose file (ROBOT_POSES), got {len(args.poses)} file(s)")
        robot_path = args.poses[0]
        robot = io.read_poses(robot_path, args.robot_format or args.format, unit=args.units, invert=args.invert_robot)
        column = io.read_image_column(robot_path) if robot.format == "csv" else None
        images = pair_images(list_images(args.images), column, robot_path, len(robot.poses))
        inputs = [robot_path]
    if board is None:
        raise _Usage("--board BOARD.yaml is needed to calibrate from images")
    inputs += [p for p in (args.board, args.intrinsics) if p]
    return robot, images, board, intrinsics, inputs


def _calibrate_images(args: argparse.Namespace) -> int:
    from .handeye import calibrate_images

    if (
        args.method != "auto"
        or args.time_offset is not None
        or args.planar
        or args.fixed_z is not None
        or args.camera_scale is not None
    ):
        raise _Usage(
            "--method, --time-offset, --planar, --fixed-z and --camera-scale apply to pose files, not to --images"
        )
    _progress("reading the robot poses, the board and the intrinsics")
    robot, images, board, intrinsics, inputs = _image_inputs(args)
    _check_outputs(args, inputs)
    bar = _ProgressBar()
    try:
        result = calibrate_images(
            robot.poses,
            images,
            board,
            intrinsics,
            setup=args.setup,
            refine_intrinsics=True if args.refine_intrinsics else None,
            seed=args.seed,
            progress=bar,
        )
    finally:
        bar.close()
    return _finish(args, result, robot.poses, None, inputs, args.units)


def _is_observation_pairs(args: argparse.Namespace) -> bool:
    if not args.pairs:
        return False
    from .handeye.images.observations import is_observation_file

    return is_observation_file(args.pairs)


def _calibrate(args: argparse.Namespace) -> int:
    if args.bag:
        return _calibrate_bag(args)
    _refuse_bag_options(args)
    if args.images or _is_observation_pairs(args):
        return _calibrate_images(args)
    if args.board or args.intrinsics or args.refine_intrinsics:
        raise _Usage("--board, --intrinsics and --refine-intrinsics apply with --images only")
    from .handeye import calibrate

    scale = _camera_scale(args.camera_scale)
    _progress("reading pose files")
    robot, camera, inputs = _read_sides(args)
    _check_outputs(args, inputs)
    bar = _ProgressBar()
    try:
        if args.time_offset is not None:
            from .handeye.streams import calibrate_streams, pair_streams

            offset = _time_offset(args.time_offset)
            _progress(f"pairing {len(camera.poses)} camera poses with the robot stream")
            result, _ = calibrate_streams(
                robot,
                camera,
                args.setup,
                time_offset=offset,
                method=args.method,
                seed=args.seed,
                tol=args.tolerance,
                progress=bar,
                **_planar_options(args),
                camera_scale=scale,
            )
            assert result.time_offset is not None
            # The report shows the pairs the calibration used, not the raw streams.
            pairs = pair_streams(robot, camera, result.time_offset)
            G, C = pairs.T_base_gripper, pairs.T_camera_target
        else:
            if len(robot.poses) != len(camera.poses):
                raise _io_error(inputs[-1], f"has {len(camera.poses)} poses but {inputs[0]} has {len(robot.poses)}")
            _progress(f"calibrating {len(robot.poses)} poses ({args.method})")
            result = calibrate(
                robot,
                camera,
                args.setup,
                method=args.method,
                seed=args.seed,
                tol=args.tolerance,
                progress=bar,
                **_planar_options(args),
                **_covariance_options(args, len(robot.poses)),
                camera_scale=scale,
            )
            G, C = robot.poses, camera.poses
    finally:
        bar.close()
    return _finish(args, result, G, C, inputs, args.units)


def _camera_scale(value: str | None) -> float | str | None:
    """``--camera-scale``: None, "estimate" or a positive number; anything else is a usage error."""
    if value is None or value == "estimate":
        return value
    try:
        number = float(value)
    except ValueError:
        number = float("nan")
    if not (number > 0 and number != float("inf")):
        raise _Usage(
            "--camera-scale expects 'estimate' or a positive number (t_camera_metric = s * t_camera_file), "
            f"got {value!r}"
        )
    return number


def _time_offset(value: str) -> float | str:
    from .errors import DualQuatError
    from .handeye.streams import parse_time_offset

    try:
        return parse_time_offset(value)
    except DualQuatError as exc:
        raise _Usage(str(exc)) from None


def _refuse_bag_options(args: argparse.Namespace) -> None:
    for option, value in (
        ("--robot-frames", args.robot_frames),
        ("--camera-frames", args.camera_frames),
        ("--start", args.start),
        ("--end", args.end),
        ("--stations", args.stations),
    ):
        if value is not None:
            raise _Usage(f"{option} applies to --bag only")


def _check_bag_args(args: argparse.Namespace) -> None:
    if args.poses or args.pairs:
        raise _Usage("give either --bag FILE or pose files (or --pairs FILE), not both")
    if not args.robot_frames or not args.camera_frames:
        raise _Usage("--bag needs --robot-frames BASE TOOL and --camera-frames CAMERA TARGET")
    if args.units != "m":
        raise _Usage("bags are in metres (ROS REP 103): --units does not apply to --bag")
    for option, given in (
        ("--invert-robot", args.invert_robot),
        ("--invert-camera", args.invert_camera),
        ("--format", args.format != "auto"),
        ("--robot-format", args.robot_format),
        ("--camera-format", args.camera_format),
    ):
        if given:
            hint = " (name the frames the other way round instead)" if option.startswith("--invert") else ""
            raise _Usage(f"{option} does not apply to --bag{hint}")


def _calibrate_bag(args: argparse.Namespace) -> int:
    from .handeye.streams import calibrate_stations, calibrate_streams, pair_streams
    from .io.ros import read_streams, result_frames

    _check_bag_args(args)
    scale = _camera_scale(args.camera_scale)
    inputs = list(args.bag)
    _check_outputs(args, inputs)
    offset = _time_offset(args.time_offset) if args.time_offset is not None else None
    _progress(f"reading {', '.join(inputs)}")
    streams = read_streams(inputs, args.robot_frames, args.camera_frames, start=args.start, end=args.end)
    robot, camera = streams.robot, streams.camera
    lines = [
        f"bags: {', '.join(inputs)}",
        f"robot: {streams.buffer.describe(*streams.robot_frames)}: {_samples(robot)}",
        f"camera: {streams.buffer.describe(*streams.camera_frames)}: {_samples(camera)}",
    ]
    bar = _ProgressBar()
    try:
        if args.stations:
            result, stations = calibrate_stations(
                robot,
                camera,
                args.setup,
                time_offset=0.0 if offset is None else offset,
                method=args.method,
                seed=args.seed,
                progress=bar,
                **_planar_options(args),
                camera_scale=scale,
            )
            assumed = "; time offset 0 assumed (--time-offset to give or estimate one)" if offset is None else ""
            lines.append(f"stations: {stations.describe()}{assumed}")
            G, C = stations.T_base_gripper, stations.T_camera_target
        else:
            result, _ = calibrate_streams(
                robot,
                camera,
                args.setup,
                time_offset="auto" if offset is None else offset,
                method=args.method,
                seed=args.seed,
                progress=bar,
                **_planar_options(args),
                camera_scale=scale,
            )
            assert result.time_offset is not None
            pairs = pair_streams(robot, camera, result.time_offset)
            G, C = pairs.T_base_gripper, pairs.T_camera_target
    finally:
        bar.close()
    frames = result_frames(args.setup, streams.robot_frames, streams.camera_frames)
    return _finish(args, result, G, C, inputs, "m", frames=frames, preface=lines)


def _samples(series: Any) -> str:
    return f"{len(series)} samples, stamped {series.times[0]:.3f} .. {series.times[-1]:.3f} s from the recording start"


def _finish(
    args: argparse.Namespace,
    result: Any,
    G: Any,
    C: Any,
    inputs: list[str],
    unit: str,
    *,
    frames: dict[str, tuple[str, str]] | None = None,
    preface: Sequence[str] = (),
) -> int:
    """Write the outputs (made in memory first, then each atomically, all or none), then print the summary."""
    from .handeye.export import render_result, result_to_dict
    from .io._atomic import atomic_writer

    hint = result.convention_hint
    if hint is not None and not getattr(args, "accept_poor_fit", False):
        from .errors import DualQuatError

        raise DualQuatError(
            f"poor fit: {hint.text(_spell_fix(args), unit)}. Nothing was written; add --accept-poor-fit to write the "
            "result of the conventions as given"
        )
    # Every output is made in memory first, then written (each atomically), then the
    # summary printed: an error leaves no file behind, a closed stdout loses no file.
    texts: list[tuple[str, str]] = []
    if args.output:
        data = result_to_dict(result, inputs=inputs, length_unit=unit, frames=frames)
        texts.append((args.output, render_result(args.output, data)))
    if args.report:
        _progress("writing the report")
        from .report import render_report

        html = render_report(result, T_base_gripper=G, T_camera_target=C, inputs=inputs, length_unit=unit)
        texts.append((args.report, html))
    with _all_or_none([path for path, _ in texts]):
        for path, text in texts:
            with atomic_writer(path, overwrite=True, protect=tuple(inputs)) as f:
                f.write(text)
    for line in preface:
        print(line)
    if hint is not None:
        print(f"warning: poor fit: {hint.text(_spell_fix(args), unit)}")
    print(_summary(result, unit))
    if texts:
        print("wrote " + ", ".join(path for path, _ in texts))
    return EXIT_OK


# -- plan ---------------------------------------------------------------------------------


def _numbers(text: str | None, option: str, count: int) -> tuple[float, ...] | None:
    """`count` comma-separated numbers of an option (None if not given)."""
    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != count:
        raise _Usage(f"{option} expects {count} comma-separated numbers, got {text!r}")
    return values


_ANGLE_UNITS = {"deg": 1.0, "rad": 180.0 / 3.141592653589793, "mrad": 0.18 / 3.141592653589793}
_LENGTH_UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}


def _plan_tolerance(text: str, units: str) -> tuple[float, float]:
    """``0.1deg,0.5mm`` -> (degrees, length in `units`); both parts need a unit."""
    import re

    match = re.fullmatch(r"\s*([0-9.eE+-]+)\s*(deg|rad|mrad)\s*,\s*([0-9.eE+-]+)\s*(mm|cm|m)\s*", text)
    if match is None:
        raise _Usage(f"--tolerance expects a rotation and a length with units, like 0.1deg,0.5mm, got {text!r}")
    try:
        rotation, length = float(match[1]), float(match[3])
    except ValueError:
        raise _Usage(f"--tolerance expects numbers, like 0.1deg,0.5mm, got {text!r}") from None
    per_unit = 1000.0 if units == "mm" else 1.0
    return rotation * _ANGLE_UNITS[match[2]], length * _LENGTH_UNITS[match[4]] * per_unit


def _one_pose(path: str, fmt: str, units: str, option: str) -> Any:
    from . import io

    series = io.read_poses(path, fmt, unit=units)  # type: ignore[arg-type]
    if len(series.poses) != 1:
        raise _io_error(path, f"holds {len(series.poses)} poses; {option} takes a file with exactly one")
    return series.poses[0]


def _visibility(args: argparse.Namespace, per_unit: float) -> Any:
    from .handeye.planning import Visibility

    given = [args.intrinsics, args.image_size, args.board_size]
    if not any(given):
        return None
    if not all(given):
        raise _Usage("the visibility check needs all three of --intrinsics, --image-size and --board-size")
    fx, fy, cx, cy = _numbers(args.intrinsics, "--intrinsics", 4) or ()
    import numpy as np

    K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
    distance = _numbers(args.distance, "--distance", 2) or (0.0, float("inf"))
    return Visibility(
        K,
        _numbers(args.image_size, "--image-size", 2) or (),  # type: ignore[arg-type]
        _numbers(args.board_size, "--board-size", 2) or (),  # type: ignore[arg-type]
        board_origin=_numbers(args.board_origin, "--board-origin", 2) or (0.0, 0.0),  # type: ignore[arg-type]
        face=args.board_face,
        max_obliquity_deg=args.max_obliquity,
        distance=distance,  # type: ignore[arg-type]
    )


def _check_plan_outputs(args: argparse.Namespace, inputs: list[str]) -> None:
    """Refuse bad output paths before any work."""
    from .io._atomic import check_writable

    if args.output and Path(args.output).suffix.lower() not in (".csv", ".json", ".yml", ".yaml"):
        raise _Usage(f"the pose file must end in .csv, .json, .yml or .yaml, got {args.output!r}")
    if args.output and args.report and Path(args.output).resolve() == Path(args.report).resolve():
        raise _Usage(f"-o and --report name the same file {args.output!r}")
    for path in (p for p in (args.output, args.report) if p):
        if not Path(path).resolve().parent.is_dir():
            raise _Usage(f"the folder of {path!r} does not exist")
        check_writable(path, overwrite=True, protect=tuple(inputs))


def _plan_summary(plan: Any, unit: str, noise_source: str) -> str:
    import math

    def sigma(s: Any) -> str:
        if not math.isfinite(s.rotation_deg):
            return f"{'-':>12} {'-':>14}"
        return f"{s.rotation_deg:>8.3g} deg {s.translation:>10.3g} {unit}"

    tolerance = f", tolerance {plan.tolerance[0]:.3g} deg, {plan.tolerance[1]:.3g} {unit}" if plan.tolerance else ""
    nz = plan.noise
    rotation = math.degrees(math.hypot(nz.camera_rotation, nz.robot_rotation))
    lines = [
        f"pose plan: {plan.setup}, criterion {plan.criterion}{tolerance}",
        f"candidates: {plan.n_candidates}, with the target in view: {int(plan.visible.sum())}",
        f"pose noise (per axis, robot and camera combined, {noise_source}): rotation {rotation:.3g} deg, "
        f"translation {nz.translation:.3g} {unit}",
    ]

    def prose(s: Any) -> str:
        return (
            f"{s.rotation_deg:.3g} deg, {s.translation:.3g} {unit}" if math.isfinite(s.rotation_deg) else "undetermined"
        )

    if plan.recorded_sigma is not None:
        lines.append(f"recorded: {plan.n_recorded} poses, X 1-sigma {prose(plan.recorded_sigma)}")
    lines.append("step  candidate   predicted X 1-sigma (rotation, translation)")
    for k, (i, s) in enumerate(zip(plan.indices, plan.X_sigma, strict=True), start=1):
        lines.append(f"{k:>4}  {int(i):>9}   {sigma(s)}")
    lines.append(f"with every candidate: X 1-sigma {prose(plan.all_candidates_sigma)}")
    if plan.tolerance is not None:
        if plan.needed is None:
            lines.append("needed for the tolerance: not reached within 200 more poses")
        elif plan.needed <= len(plan.indices):
            lines.append(f"needed for the tolerance: the first {plan.needed} of these poses")
        else:
            lines.append(
                f"needed for the tolerance: {plan.needed} poses "
                f"(plan again with --poses {plan.needed} for the best set)"
            )
    return "\n".join(lines)


def _plan(args: argparse.Namespace) -> int:
    from . import io
    from .handeye import calibrate, plan_poses
    from .handeye.planning import around_target, in_camera_view, read_candidates
    from .io._atomic import atomic_writer

    per_unit = 1000.0 if args.units == "mm" else 1.0
    tolerance = _plan_tolerance(args.tolerance, args.units) if args.tolerance else None
    for option, value in (("--poses", args.poses), ("--count", args.count)):
        if value < 1:
            raise _Usage(f"{option} must be at least 1, got {value}")
    if (args.robot_noise is None) != (args.camera_noise is None):
        raise _Usage("give both --robot-noise and --camera-noise, or neither (then --recorded estimates them)")
    if args.robot_noise is None and not args.recorded:
        raise _Usage("give --robot-noise and --camera-noise, or --recorded ROBOT CAMERA to estimate them from")
    if args.candidates and not args.recorded and not (args.x_guess and args.y_guess):
        raise _Usage("--candidates needs --x-guess and --y-guess, or --recorded ROBOT CAMERA to calibrate them from")
    if args.around and args.distance is None:
        raise _Usage("--around needs --distance NEAR,FAR (the camera's distance from the board centre)")
    inputs: list[str] = []
    recorded = None
    estimated = None
    n_read = 0
    if args.recorded:
        robot_path, camera_path = args.recorded
        robot = io.read_poses(robot_path, args.format, unit=args.units)
        camera = io.read_poses(camera_path, args.format, unit=args.units)
        if len(robot.poses) != len(camera.poses):
            raise _io_error(camera_path, f"has {len(camera.poses)} poses but {robot_path} has {len(robot.poses)}")
        recorded = (robot.poses, camera.poses)
        n_read = len(robot.poses)
        inputs += [robot_path, camera_path]
    X = _one_pose(args.x_guess, args.format, args.units, "--x-guess") if args.x_guess else None
    Y = _one_pose(args.y_guess, args.format, args.units, "--y-guess") if args.y_guess else None
    inputs += [p for p in (args.x_guess, args.y_guess, args.candidates, args.around) if p]
    visibility = _visibility(args, per_unit)
    _check_plan_outputs(args, inputs)
    if args.candidates:
        candidates = read_candidates(args.candidates, args.format, unit=args.units)
    else:
        eye_in_hand = args.setup == "eye-in-hand"
        around = _one_pose(args.around, args.format, args.units, "--around")
        if (Y if eye_in_hand else X) is not None:
            twice = "--y-guess (T_base_target)" if eye_in_hand else "--x-guess (T_base_camera)"
            raise _Usage(f"--around already gives {twice} for {args.setup}; give one of them")
        if eye_in_hand:
            Y = around
        else:
            X = around
        if (X if eye_in_hand else Y) is None:
            need = "--x-guess (T_gripper_camera)" if eye_in_hand else "--y-guess (T_gripper_target)"
            if recorded is None:
                raise _Usage(f"--around for {args.setup} needs {need} or --recorded ROBOT CAMERA")
            _progress(f"calibrating the {len(recorded[0])} recorded poses")
            first = calibrate(recorded[0], recorded[1], args.setup, method="auto")
            X, Y = (first.X, Y) if eye_in_hand else (X, first.Y)
            # The plan reuses this calibration: its inliers, and its noise unless given.
            recorded = (recorded[0][first.inliers], recorded[1][first.inliers])
            estimated = first.noise
        distance = _numbers(args.distance, "--distance", 2)
        roll = _numbers(args.roll, "--roll", 2)
        _progress(f"generating {args.count} candidates")
        if eye_in_hand:
            candidates = around_target(
                Y,
                X,
                args.count,
                distance=distance,  # type: ignore[arg-type]
                cone_deg=_numbers(args.cone, "--cone", 2),  # type: ignore[arg-type]
                roll_deg=roll,  # type: ignore[arg-type]
                face=args.board_face,
                visibility=visibility,
                seed=args.seed,
            )
        else:
            candidates = in_camera_view(
                X,
                Y,
                args.count,
                distance=distance,  # type: ignore[arg-type]
                half_angle_deg=args.half_angle,
                tilt_deg=args.tilt,
                roll_deg=roll,  # type: ignore[arg-type]
                face=args.board_face,
                visibility=visibility,
                seed=args.seed,
            )
    noise: dict[str, Any] = {}
    if args.robot_noise is not None:
        noise = {
            "robot_noise": (args.robot_noise[0], args.robot_noise[1] * per_unit),
            "camera_noise": (args.camera_noise[0], args.camera_noise[1] * per_unit),
        }
    elif estimated is not None:
        noise = {"noise": estimated}
    _progress(f"planning {args.poses} of {len(candidates)} candidates")
    plan = plan_poses(
        candidates,
        args.setup,
        args.poses,
        X,
        Y,
        recorded=recorded,
        criterion=args.criterion,
        tolerance=tolerance,
        visibility=visibility,
        **noise,
    )
    texts: list[tuple[str, str]] = []
    if args.report:
        _progress("writing the page")
        from .report.plan_page import render_plan_page

        html = render_plan_page(
            plan,
            candidates=candidates[plan.visible],
            recorded=None if recorded is None else recorded[0],
            length_unit=args.units,
            inputs=inputs,
        )
        texts.append((args.report, html))
    outputs = [p for p in (args.output, args.report) if p]
    with _all_or_none(outputs):
        if args.output:
            series = io.PoseSeries(plan.T_base_gripper, None, None, "memory", args.units)
            io.write_poses(args.output, series, overwrite=True, protect=tuple(inputs))
        for path, text in texts:
            with atomic_writer(path, overwrite=True, protect=tuple(inputs)) as f:
                f.write(text)
    source = "given" if args.robot_noise is not None else f"estimated from the {n_read} recorded poses"
    print(_plan_summary(plan, args.units, source))
    if outputs:
        print("wrote " + ", ".join(outputs))
    return EXIT_OK


# -- convert and simulate ----------------------------------------------------------------


def _convert(args: argparse.Namespace) -> int:
    from . import io

    written = io.convert(
        args.input,
        args.output,
        in_format=args.from_format,
        out_format=args.to_format,
        unit=args.units,
        to_unit=args.to_units,
        invert=args.invert,
        invert_robot=args.invert_robot,
        invert_camera=args.invert_camera,
        overwrite=args.overwrite,
        tol=args.tolerance,
    )
    print(f"wrote {args.output}")
    sides = written if isinstance(written, tuple) else (written,)
    names = ("robot ", "camera ") if len(sides) == 2 else ("",)
    for name, series in zip(names, sides, strict=True):
        if series.repairs is not None and series.repairs.any:
            print(f"{name}poses: {series.repairs}")
    return EXIT_OK


def _simulate(args: argparse.Namespace) -> int:
    import json

    from . import io
    from ._validation import UNIT_TOL
    from .handeye import simulate
    from .io._atomic import atomic_writer

    if args.noise and (args.robot_noise or args.camera_noise):
        given = " and ".join(
            o for o, v in (("--robot-noise", args.robot_noise), ("--camera-noise", args.camera_noise)) if v
        )
        raise _Usage(f"--noise sets both sides; give it or {given}, not both")
    robot_noise = tuple(args.noise or args.robot_noise or _ROBOT_NOISE)
    camera_noise = tuple(args.noise or args.camera_noise or _CAMERA_NOISE)
    _progress(f"simulating {args.poses} stations")
    sim = simulate(
        args.setup,
        args.poses,
        robot_noise=robot_noise,
        camera_noise=camera_noise,
        outlier_fraction=args.outliers,
        units=args.units,
        seed=args.seed,
        camera_scale=args.camera_scale,
    )
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ext = {"csv": ".csv", "tum": ".tum", "json": ".json"}[args.format]
    robot_path, camera_path = out / f"robot_poses{ext}", out / f"camera_poses{ext}"
    times = None
    if args.format == "tum":
        import numpy as np

        times = np.arange(args.poses, dtype=float)
    from .io._atomic import check_writable

    for path in (robot_path, camera_path, out / "truth.json"):
        check_writable(path, overwrite=args.overwrite)  # all refused before any is written
    truth: dict[str, Any] = {
        "setup": sim.setup,
        "units": sim.units,
        "seed": sim.seed,
        "robot_noise": {"rotation_rad": robot_noise[0], "translation_m": robot_noise[1]},
        "camera_noise": {"rotation_rad": camera_noise[0], "translation_m": camera_noise[1]},
        "outliers": [int(i) for i in sim.outliers.nonzero()[0]],
        "X": {
            "frame": "T_gripper_camera" if sim.setup == "eye-in-hand" else "T_base_camera",
            "matrix_row_major": [[float(v) for v in row] for row in sim.X],
        },
        "Y": {
            "frame": "T_base_target" if sim.setup == "eye-in-hand" else "T_gripper_target",
            "matrix_row_major": [[float(v) for v in row] for row in sim.Y],
        },
        "files": {"T_base_gripper": robot_path.name, "T_camera_target": camera_path.name},
        "tolerance": UNIT_TOL,
    }
    if sim.camera_scale != 1.0:  # t_camera_metric = camera_scale * t_camera_file
        truth["camera_scale"] = sim.camera_scale
    truth_text = json.dumps(truth, indent=2) + "\n"
    with _all_or_none([robot_path, camera_path, out / "truth.json"]):
        for path, poses in ((robot_path, sim.T_base_gripper), (camera_path, sim.T_camera_target)):
            series = io.PoseSeries(poses, times, None, "memory", args.units)
            io.write_poses(path, series, args.format, overwrite=args.overwrite)
        with atomic_writer(out / "truth.json", overwrite=args.overwrite) as f:
            f.write(truth_text)
    print(f"wrote {robot_path}, {camera_path}, {out / 'truth.json'}")
    return EXIT_OK


def _detect(args: argparse.Namespace) -> int:
    from .handeye.images import read_board, read_intrinsics
    from .handeye.images.poses import detect_poses, list_images, write_camera_poses
    from .io._atomic import check_writable

    covariance = args.covariance or str(Path(args.output).with_suffix("")) + ".covariance.json"
    if Path(args.output).suffix.lower() != ".csv":
        raise _Usage(f"the camera pose file must end in .csv, got {args.output!r}")
    for path in (args.output, covariance):
        if not Path(path).resolve().parent.is_dir():
            raise _Usage(f"the folder of {path!r} does not exist")
        check_writable(path, overwrite=args.overwrite)
    board = read_board(args.board)
    intrinsics = read_intrinsics(args.intrinsics) if args.intrinsics else None
    images = list_images(args.images)
    bar = _ProgressBar()
    try:
        poses = detect_poses(images, board, intrinsics, pixel_noise=args.pixel_noise, progress=bar)
    finally:
        bar.close()
    with _all_or_none([args.output, covariance]):
        write_camera_poses(args.output, poses, covariance, length_unit=args.units, overwrite=args.overwrite)
    for name, reason in poses.skipped:
        print(f"skipped {name}: {reason}", file=sys.stderr)
    print(
        f"target found in {len(poses.names)} of {len(images)} images; "
        f"PnP RMS median {_median(poses.rms):.3g} px, pixel noise {poses.pixel_noise:.3g} px"
    )
    print(f"wrote {args.output}, {covariance}")
    return EXIT_OK


def _median(values: Any) -> float:
    import numpy as np

    return float(np.median(values))


# -- ROS: bag-info and export ------------------------------------------------------------


def _bag_info(args: argparse.Namespace) -> int:
    from .io.ros import bag_info

    _progress(f"reading {', '.join(args.bags)}")
    print(bag_info(args.bags))
    return EXIT_OK


def _export(args: argparse.Namespace) -> int:
    from .handeye.export import read_result
    from .io._atomic import atomic_writer, check_writable
    from .io.ros import render_export

    if args.output:
        if not Path(args.output).resolve().parent.is_dir():
            raise _Usage(f"the folder of {args.output!r} does not exist")
        check_writable(args.output, overwrite=args.overwrite, protect=(args.result,))
    data = read_result(args.result)
    X = data.get("X")
    recorded = X if isinstance(X, dict) else {}
    if not (args.parent_frame or recorded.get("parent_frame")) or not (args.child_frame or recorded.get("child_frame")):
        raise _Usage(
            f"{args.result} names no ROS frames for X (it was not calibrated from a bag): "
            "give --parent-frame F --child-frame F"
        )
    text = render_export(
        data, args.to, parent_frame=args.parent_frame, child_frame=args.child_frame, source=args.result
    )
    if not args.output:
        sys.stdout.write(text)
        return EXIT_OK
    with atomic_writer(args.output, overwrite=args.overwrite, protect=(args.result,)) as f:
        f.write(text)
    print(f"wrote {args.output}")
    return EXIT_OK


_COMMANDS = {
    "calibrate": _calibrate,
    "plan": _plan,
    "detect": _detect,
    "convert": _convert,
    "simulate": _simulate,
    "bag-info": _bag_info,
    "export": _export,
}


#: Options whose values may start with "-" (negative numbers, "-z"): argparse would read
#: such a value as an option, so "--roll -45,45" is passed on as "--roll=-45,45".
_SIGNED_VALUES = frozenset({"--board-origin", "--board-face", "--roll", "--cone", "--distance", "--intrinsics"})


def _join_signed_values(argv: Sequence[str]) -> list[str]:
    out: list[str] = []
    tokens = list(argv)
    k = 0
    while k < len(tokens):
        token = tokens[k]
        if (
            token in _SIGNED_VALUES
            and k + 1 < len(tokens)
            and tokens[k + 1][:2] in ("-z", *(f"-{c}" for c in ".0123456789"))
        ):
            out.append(f"{token}={tokens[k + 1]}")
            k += 2
            continue
        out.append(token)
        k += 1
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``dualquat`` command with `argv` (default: ``sys.argv[1:]``); return the exit code."""
    parser = _parser()
    argv = _join_signed_values(sys.argv[1:] if argv is None else argv)
    args, extra = parser.parse_known_args(argv)
    if extra and args.command == "calibrate" and not any(e.startswith("-") for e in extra):
        args.poses = [*args.poses, *extra]  # pose files given on both sides of an option
    elif extra:
        parser.parse_args(argv)  # reports the unrecognized arguments, exit 2
    from .errors import DegenerateMotionError, DualQuatError, one_line

    def fail(what: str, exc: BaseException | str, code: int) -> int:
        if args.debug:
            raise  # the exception being handled, with its traceback
        # One line, whatever the message quotes from a file (a raw CR, a tab, an escape).
        print(f"dualquat {args.command}: {what}: {one_line(str(exc))}", file=sys.stderr)
        return code

    import warnings

    try:
        with warnings.catch_warnings():
            # The library's warnings (a convention hint) are in the result, which the
            # commands print in one line each: no second, multi-line copy on stderr.
            warnings.simplefilter("ignore", UserWarning)
            code = _COMMANDS[args.command](args)
        sys.stdout.flush()  # a closed pipe shows here, inside the handler, not at exit
        return code
    except BrokenPipeError:  # the reader of our output went away (e.g. `| head`): files are written
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # so that the flush at exit does not fail again
        return EXIT_OK
    except _Usage as exc:
        if not args.debug:
            parser.print_usage(sys.stderr)
        return fail("error", exc, EXIT_USAGE)
    except DegenerateMotionError as exc:
        return fail("degenerate motions", exc, EXIT_DEGENERATE)
    except (DualQuatError, OSError) as exc:
        text = f"{exc.filename}: {exc.strerror}" if isinstance(exc, OSError) and exc.filename else str(exc)
        return fail("error", text, EXIT_DATA)
    except ImportError as exc:  # an optional dependency (matplotlib for --report)
        return fail("error", exc, EXIT_DATA)
    except Exception as exc:  # a bug: still one line, and the way to the traceback
        return fail("internal error", f"{type(exc).__name__}: {exc} (run again with --debug for the traceback)", 1)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
