"""The ``dualquat`` command: argument parsing and wiring only.

Subcommands: ``calibrate`` (hand-eye calibration from pose files or ROS bags),
``convert`` (between pose-file formats, units and directions), ``simulate`` (example
data with known truth), ``bag-info`` (what a ROS bag holds) and ``export`` (a result as
ROS launch-file material).  Expected errors print one line on stderr and exit non-zero:
2 for usage, 3 for bad input data, 4 for degenerate or ill-conditioned motions; a traceback
only with ``--debug``.  Heavy modules are imported inside the commands, so that
``dualquat --help`` is fast.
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


def _parser() -> argparse.ArgumentParser:
    from . import __version__
    from .handeye import METHODS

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
    c.add_argument("--pairs", metavar="FILE", help="one file holding both sides (MoveIt JSON, camodocal YAML)")
    c.add_argument("--setup", required=True, choices=_SETUPS)
    c.add_argument("--method", default="auto", choices=METHODS, help="solver (default: auto)")
    c.add_argument("-o", "--output", metavar="FILE", help="write the result (.json, .yaml or .yml)")
    c.add_argument("--report", metavar="FILE", help="write a self-contained HTML report")
    c.add_argument("--format", default="auto", help="format of both pose files (default: from the content)")
    c.add_argument("--robot-format", help="format of the robot pose file")
    c.add_argument("--camera-format", help="format of the camera pose file")
    c.add_argument("--units", default="m", choices=("m", "mm"), help="length unit of the files (default: m)")
    c.add_argument("--invert-robot", action="store_true", help="the robot file stores T_gripper_base")
    c.add_argument("--invert-camera", action="store_true", help="the camera file stores T_target_camera")
    c.add_argument("--seed", type=int, default=0, help="seed of the robust sampling (default: 0)")
    c.add_argument(
        "--time-offset",
        metavar="auto|SECONDS",
        help="the files are timestamped streams on different clocks (TUM, ETH, CSV with a time column): "
        "pair them by time, with this offset (camera clock minus robot clock) or one estimated from the data; "
        "with --bag the default is auto (0 with --stations auto)",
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
    c.add_argument("--debug", action="store_true", help="show tracebacks")

    v = sub.add_parser("convert", help="convert a pose file to another format, unit or direction")
    v.add_argument("input", metavar="IN")
    v.add_argument("output", metavar="OUT")
    v.add_argument("--from-format", default="auto")
    v.add_argument("--to-format", default="auto")
    v.add_argument("--units", default="m", choices=("m", "mm"), help="length unit of IN (default: m)")
    v.add_argument("--to-units", choices=("m", "mm"), help="length unit of OUT (default: that of IN)")
    v.add_argument("--invert", action="store_true", help="invert every transform (single-series files)")
    v.add_argument("--invert-robot", action="store_true", help="invert the robot side (pair files)")
    v.add_argument("--invert-camera", action="store_true", help="invert the camera side (pair files)")
    v.add_argument("--overwrite", action="store_true", help="replace OUT if it exists")
    v.add_argument("--debug", action="store_true")

    s = sub.add_parser("simulate", help="write simulated pose files with known truth")
    s.add_argument("out_dir", metavar="OUT_DIR")
    s.add_argument("--setup", required=True, choices=_SETUPS)
    s.add_argument("--poses", type=int, default=20, help="number of stations (default: 20)")
    s.add_argument(
        "--noise",
        type=float,
        nargs=2,
        metavar=("ROT", "TRANS"),
        help="noise on both sides: rotation (rad) and translation (m) standard deviations",
    )
    s.add_argument("--robot-noise", type=float, nargs=2, metavar=("ROT", "TRANS"), default=(0.001, 0.001))
    s.add_argument("--camera-noise", type=float, nargs=2, metavar=("ROT", "TRANS"), default=(0.002, 0.005))
    s.add_argument("--outliers", type=float, default=0.0, metavar="FRACTION", help="fraction of gross errors")
    s.add_argument("--units", default="m", choices=("m", "mm"))
    s.add_argument("--format", default="csv", choices=("csv", "tum", "json"), help="pose file format (default: csv)")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--overwrite", action="store_true", help="replace existing files in OUT_DIR")
    s.add_argument("--debug", action="store_true")
    i = sub.add_parser("bag-info", help="list the topics, frames, rates and time spans of ROS bags")
    i.add_argument(
        "bags", nargs="+", metavar="FILE", help="a ROS 1 .bag, a ROS 2 bag directory, or a .mcap / .db3 file"
    )
    i.add_argument("--debug", action="store_true")

    from .io.ros.export import EXPORT_FORMATS

    e = sub.add_parser("export", help="write a calibration result for ROS (static transform, URDF, easy_handeye)")
    e.add_argument("result", metavar="RESULT", help="a result file written by calibrate -o (.json, .yaml or .yml)")
    e.add_argument("--to", required=True, choices=EXPORT_FORMATS, help="what to write")
    e.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of printing")
    e.add_argument("--parent-frame", metavar="F", help="the ROS parent frame of X (default: from the result)")
    e.add_argument("--child-frame", metavar="F", help="the ROS child frame of X (default: from the result)")
    e.add_argument("--overwrite", action="store_true", help="replace FILE if it exists")
    e.add_argument("--debug", action="store_true")
    return p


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
        )
        return robot, camera, [args.pairs]
    if len(args.poses) != 2:
        raise _Usage(f"expected ROBOT_POSES CAMERA_POSES (or --pairs FILE), got {len(args.poses)} file(s)")
    robot_path, camera_path = args.poses
    robot = io.read_poses(robot_path, args.robot_format or args.format, unit=args.units, invert=args.invert_robot)
    camera = io.read_poses(camera_path, args.camera_format or args.format, unit=args.units, invert=args.invert_camera)
    return robot, camera, [robot_path, camera_path]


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
        lines.append(
            f"estimated pose noise (per axis, robot and camera combined): rotation {rot:.3g} deg, "
            f"translation {nz.translation:.3g} {unit}"
        )
    for w in result.diagnostics.warnings:
        lines.append(f"warning: {w}")
    return "\n".join(lines)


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


def _calibrate(args: argparse.Namespace) -> int:
    from .handeye import calibrate

    if args.bag:
        return _calibrate_bag(args)
    _refuse_bag_options(args)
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
                robot, camera, args.setup, time_offset=offset, method=args.method, seed=args.seed, progress=bar
            )
            assert result.time_offset is not None
            pairs = pair_streams(robot, camera, result.time_offset)
            G, C = pairs.T_base_gripper, pairs.T_camera_target
        else:
            if len(robot.poses) != len(camera.poses):
                raise _io_error(inputs[-1], f"has {len(camera.poses)} poses but {inputs[0]} has {len(robot.poses)}")
            _progress(f"calibrating {len(robot.poses)} poses ({args.method})")
            result = calibrate(robot.poses, camera.poses, args.setup, method=args.method, seed=args.seed, progress=bar)
            G, C = robot.poses, camera.poses
    finally:
        bar.close()
    return _finish(args, result, G, C, inputs, args.units)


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
    print(_summary(result, unit))
    if texts:
        print("wrote " + ", ".join(path for path, _ in texts))
    return EXIT_OK


# -- convert and simulate ----------------------------------------------------------------


def _convert(args: argparse.Namespace) -> int:
    from . import io

    io.convert(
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
    )
    print(f"wrote {args.output}")
    return EXIT_OK


def _simulate(args: argparse.Namespace) -> int:
    import json

    from . import io
    from ._validation import UNIT_TOL
    from .handeye import simulate
    from .io._atomic import atomic_writer

    robot_noise = tuple(args.noise) if args.noise else tuple(args.robot_noise)
    camera_noise = tuple(args.noise) if args.noise else tuple(args.camera_noise)
    _progress(f"simulating {args.poses} stations")
    sim = simulate(
        args.setup,
        args.poses,
        robot_noise=robot_noise,
        camera_noise=camera_noise,
        outlier_fraction=args.outliers,
        units=args.units,
        seed=args.seed,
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
    truth_text = json.dumps(truth, indent=2) + "\n"
    with _all_or_none([robot_path, camera_path, out / "truth.json"]):
        for path, poses in ((robot_path, sim.T_base_gripper), (camera_path, sim.T_camera_target)):
            series = io.PoseSeries(poses, times, None, "memory", args.units)
            io.write_poses(path, series, args.format, overwrite=args.overwrite)
        with atomic_writer(out / "truth.json", overwrite=args.overwrite) as f:
            f.write(truth_text)
    print(f"wrote {robot_path}, {camera_path}, {out / 'truth.json'}")
    return EXIT_OK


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
    "convert": _convert,
    "simulate": _simulate,
    "bag-info": _bag_info,
    "export": _export,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``dualquat`` command with `argv` (default: ``sys.argv[1:]``); return the exit code."""
    parser = _parser()
    args, extra = parser.parse_known_args(argv)
    if extra and args.command == "calibrate" and not any(e.startswith("-") for e in extra):
        args.poses = [*args.poses, *extra]  # pose files given on both sides of an option
    elif extra:
        parser.parse_args(argv)  # reports the unrecognized arguments, exit 2
    from .errors import DegenerateMotionError, DualQuatError

    try:
        code = _COMMANDS[args.command](args)
        sys.stdout.flush()  # a closed pipe shows here, inside the handler, not at exit
        return code
    except BrokenPipeError:  # the reader of our output went away (e.g. `| head`): files are written
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # so that the flush at exit does not fail again
        return EXIT_OK
    except _Usage as exc:
        if args.debug:
            raise
        parser.print_usage(sys.stderr)
        print(f"dualquat {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except DegenerateMotionError as exc:
        if args.debug:
            raise
        print(f"dualquat {args.command}: degenerate motions: {exc}", file=sys.stderr)
        return EXIT_DEGENERATE
    except (DualQuatError, OSError) as exc:
        if args.debug:
            raise
        text = f"{exc.filename}: {exc.strerror}" if isinstance(exc, OSError) and exc.filename else str(exc)
        print(f"dualquat {args.command}: error: {text}", file=sys.stderr)
        return EXIT_DATA
    except ImportError as exc:  # an optional dependency (matplotlib for --report)
        if args.debug:
            raise
        print(f"dualquat {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_DATA


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
