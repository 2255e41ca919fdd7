"""The long fuzz run of the pose-file readers (the CI test runs a few thousand inputs of the same engine).

Every input is a valid file of one layout (CSV with quaternions, rotation vectors or
matrices; TUM; ETH; JSON list and object; OpenCV YAML; MoveIt; camodocal) mutated by the
seeded :class:`Fuzzer` of ``tests/test_fuzz_readers.py`` (byte and bit flips,
truncation, spans cut and repeated, swapped lines, huge / tiny / NaN / inf / over-long
numbers, odd unicode, long lines, changed JSON and YAML nesting, line endings, byte-order
marks).  Each goes through its own reader and through ``read_poses`` /
``read_pose_pairs`` (format detection); every ``--cli-every``-th also through
``dualquat convert`` in-process.  The rule: a valid PoseSeries (finite rigid transforms,
finite times) or one one-line DualQuatError, no other exception, no warning; from the
command line exit 0 with the file written, or exit 3, one stderr line, nothing written.

    python benchmarks/fuzz.py                      # 100,000 inputs (a few minutes)
    python benchmarks/fuzz.py --inputs 300000 --seed 7

Prints the counts per layout and outcome, and the first input that broke the rule (then
exits 1); exits 0 when none did.
"""

from __future__ import annotations

import argparse
import importlib.util
import platform
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

from _env import source_state, version

HERE = Path(__file__).resolve().parent
ENGINE = HERE.parent / "tests" / "test_fuzz_readers.py"


def _engine():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("fuzz_engine", ENGINE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["fuzz_engine"] = module
    spec.loader.exec_module(module)
    return module


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    p.add_argument("--inputs", type=int, default=100_000, help="mutated files (default: 100000)")
    p.add_argument("--cli-every", type=int, default=20, help="every N-th input also through `dualquat convert`")
    p.add_argument("--seed", type=int, default=1, help="seed of the mutations (default: 1)")
    p.add_argument("--chunk", type=int, default=5000, help="inputs per progress line")
    args = p.parse_args(argv)
    fz = _engine()
    print(
        f"dualquat {version('dualquat')} ({source_state()}), numpy {version('numpy')}, "
        f"Python {platform.python_version()}"
    )
    print(f"{args.inputs} inputs, seed {args.seed}, every {args.cli_every}th through `dualquat convert`")
    total: Counter[tuple[str, str]] = Counter()
    start = time.perf_counter()
    done = 0
    with tempfile.TemporaryDirectory(prefix="dualquat-fuzz-") as folder:
        while done < args.inputs:
            n = min(args.chunk, args.inputs - done)
            try:
                tally = fz.run(n, n // args.cli_every, Path(folder), seed=args.seed * 1_000_003 + done)
            except AssertionError as exc:
                print(f"FAILED after about {done} inputs: {exc}")
                return 1
            total.update(tally.counts)
            done += n
            print(f"  {done:>8} inputs, {time.perf_counter() - start:7.1f} s", flush=True)
    kinds = sorted({k for k, _ in total}, key=lambda k: (k in ("auto", "cli convert"), k))
    width = max(len(k) for k in kinds)
    print(f"\n{'layout':<{width}}  {'valid series':>12}  {'DualQuatError':>13}  {'total':>7}")
    for k in kinds:
        ok, err = total[(k, "ok")], total[(k, "error")]
        print(f"{k:<{width}}  {ok:>12}  {err:>13}  {ok + err:>7}")
    calls = sum(total.values())
    print(
        f"\n{args.inputs} inputs, {calls} reader and command calls, no other outcome "
        f"({time.perf_counter() - start:.0f} s)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
