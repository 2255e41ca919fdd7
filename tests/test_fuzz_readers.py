"""Seeded fuzzing of every pose-file reader, and of ``dualquat convert`` on the same inputs.

Valid files of each format (CSV with quaternions, rotation vectors or matrices; TUM;
ETH; JSON lists and objects; OpenCV YAML; MoveIt; camodocal) are mutated by byte and
bit flips, truncation, cut and repeated spans, swapped lines, numbers replaced by huge,
tiny, NaN, inf and over-long ones, odd unicode (line and paragraph separators, NUL,
byte-order marks, non-ASCII digits, right-to-left marks), very long lines, changed
nesting of JSON brackets and YAML indentation, and changed line endings.  Each input
must give either a valid :class:`~dualquat.io.PoseSeries` (finite rigid transforms,
finite times) or a :class:`~dualquat.errors.DualQuatError` on one line (a
:class:`~dualquat.errors.PoseFileError` naming the file) -- never another exception and
never a warning.  Through the command line (``dualquat.cli.main``, in-process) each
gives exit 0 with the output written and nothing on stderr, or exit 3 with one stderr
line and no output file.

The mutation engine is :class:`Fuzzer`; ``benchmarks/fuzz.py`` runs it on 100,000 and
more inputs and prints the counts per format and outcome.
"""

from __future__ import annotations

import contextlib
import io
import os
import random
import re
import warnings
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dualquat import _core
from dualquat import io as dio
from dualquat import quaternion as qt
from dualquat.cli import main
from dualquat.errors import DualQuatError, PoseFileError

#: Inputs the test runs (the benchmark runs many more): about 25 s on one core.
N_READER_INPUTS = 2400
N_CLI_INPUTS = 240


# -- valid seed files ----------------------------------------------------------------------


def _poses(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    T = np.zeros((n, 4, 4))
    T[:, :3, :3] = qt.as_matrix(q / np.linalg.norm(q, axis=1, keepdims=True))
    T[:, :3, 3] = rng.uniform(-2, 2, (n, 3))
    T[:, 3, 3] = 1.0
    return T


def _num(x: float, digits: int | None) -> str:
    return repr(float(x)) if digits is None else f"{x:.{digits}g}"


def seed_files(seed: int = 0) -> dict[str, tuple[str, str]]:
    """``{name: (extension, text)}``: one valid file of each layout, some printed with 4 digits."""
    rng = np.random.default_rng(seed)
    T, C = _poses(rng, 4), _poses(rng, 4)
    t = 1.7e9 + np.arange(4) * 0.05
    q = qt.from_matrix(T[:, :3, :3])
    rv = qt.as_rotvec(q)
    out: dict[str, tuple[str, str]] = {}

    def rows(values: list[list[float]], sep: str, digits: int | None = None) -> str:
        return "\n".join(sep.join(_num(v, digits) for v in r) for r in values) + "\n"

    out["csv-quaternion"] = (
        ".csv",
        "t,x,y,z,qw,qx,qy,qz\n" + rows([[t[k], *T[k, :3, 3], *q[k]] for k in range(4)], ","),
    )
    out["csv-rotvec"] = (".csv", "x y z rx ry rz\n" + rows([[*T[k, :3, 3], *rv[k]] for k in range(4)], " "))
    names = ",".join(f"m{i}{j}" for i in range(3) for j in range(4))
    out["csv-matrix"] = (".csv", names + "\n" + rows([list(T[k, :3].ravel()) for k in range(4)], ",", 4))
    r33 = ",".join(f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3))
    out["csv-r33-tabs"] = (
        ".csv",
        "# a comment\n"
        + (r33 + ",x,y,z").replace(",", "\t")
        + "\n"
        + rows([[*T[k, :3, :3].ravel(), *T[k, :3, 3]] for k in range(4)], "\t", 6),
    )
    tum = [[t[k], *T[k, :3, 3], *q[k, 1:], q[k, 0]] for k in range(4)]
    out["tum"] = (".tum", "# timestamp tx ty tz qx qy qz qw\n" + rows(tum, " "))
    out["eth"] = (".eth", rows(tum, ", ", 9))

    def mat(m: np.ndarray, digits: int | None = None) -> str:
        return "[" + ", ".join("[" + ", ".join(_num(v, digits) for v in row) + "]" for row in m) + "]"

    out["json-list"] = (".json", "[\n" + ",\n".join("  " + mat(m) for m in T) + "\n]\n")
    out["json-object"] = (
        ".json",
        '{"times": ['
        + ", ".join(_num(v, None) for v in t)
        + '],\n "poses": ['
        + ", ".join(mat(m, 5) for m in T)
        + "]}\n",
    )
    out["moveit"] = (
        ".json",
        "[\n" + ",\n".join(f"  [{mat(a)}, {mat(b, 6)}]" for a, b in zip(T, C, strict=True)) + "\n]\n",
    )

    def cv(name: str, m: np.ndarray, digits: int | None = None, dt: str = "d") -> str:
        body = ", ".join(_num(v, digits) for v in m.ravel())
        return (
            f"{name}: !!opencv-matrix\n   rows: {m.shape[0]}\n   cols: {m.shape[1]}\n   dt: {dt}\n   data: [ {body} ]\n"
        )

    out["opencv-yaml"] = (
        ".yml",
        "%YAML:1.0\n---\nframeCount: 4\n" + "".join(cv(f"T_{i}", m) for i, m in enumerate(T)) + cv("times", t[:, None]),
    )
    out["camodocal"] = (
        ".yml",
        "%YAML:1.0\nframeCount: 4\n"
        + "".join(cv(f"T1_{i}", a, 6) + cv(f"T2_{i}", b) for i, (a, b) in enumerate(zip(T, C, strict=True))),
    )
    return out


#: How each layout is read: the format-specific reader, then ``auto`` (which detects it).
PAIRS = {"moveit", "camodocal"}
READERS: dict[str, Callable[[Path], Any]] = {
    "csv-quaternion": dio.read_csv,
    "csv-rotvec": dio.read_csv,
    "csv-matrix": dio.read_csv,
    "csv-r33-tabs": dio.read_csv,
    "tum": dio.read_tum,
    "eth": dio.read_eth,
    "json-list": dio.read_json,
    "json-object": dio.read_json,
    "moveit": dio.read_moveit_samples,
    "opencv-yaml": dio.read_opencv_poses,
    "camodocal": dio.read_camodocal_pairs,
}


# -- mutations -------------------------------------------------------------------------------

_NUMBER = re.compile(rb"-?\d+(\.\d*)?([eE][-+]?\d+)?")
SPECIAL_NUMBERS = [
    b"1e308",
    b"-1.7976931348623157e308",
    b"1e400",
    b"-1e400",
    b"1e-320",
    b"5e-324",
    b"-0",
    b"0",
    b"1e200",
    b"nan",
    b"NaN",
    b"-nan",
    b"inf",
    b"-inf",
    b"Infinity",
    b"-Infinity",
    b".nan",
    b".inf",
    b"-.inf",
    b"18446744073709551616",
    b"9" * 400,
    b"1" * 5000,
    b"3000000000000",
    b"300",
    b"-129",
    b"1_000",
    b"0x10",
    b"1e",
    b"--1",
    b"1.2.3",
    b"+5",
    b"  7  ",
    b"",
    b"1e-400",
    b"2.5e-309",
]
ODD_TEXT = [
    "\u2028",
    "\u2029",
    "\x00",
    "\r",
    "\n",
    "\r\n",
    "\t",
    "\x1b[2J",
    "\ufeff",
    "\u00a0",
    "\u200f",
    "\u202e",
    "é",
    "ß",
    "\U0001f600",
    "١٢٣",
    "１２",
    "½",
    "\x85",
    "\x7f",
    "#",
    ",",
    ";",
    ":",
    "'",
    '"',
    "[",
    "]",
    "{",
    "}",
    "- ",
    "!!opencv-matrix",
    "%YAML:1.0",
    "---",
    "...",
]


@dataclass
class Fuzzer:
    """Seeded mutations of a file's bytes (each call of :meth:`mutate` applies 1 to 3 of them)."""

    rng: random.Random

    def mutate(self, data: bytes, kind: str) -> tuple[bytes, list[str]]:
        names = []
        for _ in range(self.rng.choice((1, 1, 2, 3))):
            name, op = self.rng.choice(self._ops(kind))
            data = op(data)
            names.append(name)
        return data, names

    def _ops(self, kind: str) -> list[tuple[str, Callable[[bytes], bytes]]]:
        ops: list[tuple[str, Callable[[bytes], bytes]]] = [
            ("byte flip", self.byte_flip),
            ("bit flip", self.bit_flip),
            ("truncate", self.truncate),
            ("cut span", self.cut_span),
            ("repeat span", self.repeat_span),
            ("swap lines", self.swap_lines),
            ("number", self.number),
            ("number", self.number),
            ("number", self.number),
            ("unicode", self.unicode),
            ("long line", self.long_line),
            ("line endings", self.line_endings),
            ("bom", lambda d: b"\xef\xbb\xbf" + d),
        ]
        if kind.startswith(("json", "moveit")):
            ops += [("json nesting", self.json_nesting)] * 3
        if kind in ("opencv-yaml", "camodocal"):
            ops += [("yaml nesting", self.yaml_nesting)] * 3
        return ops

    def _pos(self, data: bytes) -> int:
        return self.rng.randrange(len(data) + 1)

    def byte_flip(self, data: bytes) -> bytes:
        if not data:
            return data
        k = self.rng.randrange(len(data))
        return data[:k] + bytes([self.rng.randrange(256)]) + data[k + 1 :]

    def bit_flip(self, data: bytes) -> bytes:
        if not data:
            return data
        k = self.rng.randrange(len(data))
        return data[:k] + bytes([data[k] ^ (1 << self.rng.randrange(8))]) + data[k + 1 :]

    def truncate(self, data: bytes) -> bytes:
        return data[: self._pos(data)]

    def cut_span(self, data: bytes) -> bytes:
        a = self._pos(data)
        return data[:a] + data[min(len(data), a + self.rng.randrange(1, 80)) :]

    def repeat_span(self, data: bytes) -> bytes:
        a = self._pos(data)
        b = min(len(data), a + self.rng.randrange(1, 200))
        return data[:b] + data[a:b] * self.rng.choice((1, 2, 50)) + data[b:]

    def swap_lines(self, data: bytes) -> bytes:
        lines = data.split(b"\n")
        if len(lines) > 1:
            i, j = self.rng.randrange(len(lines)), self.rng.randrange(len(lines))
            lines[i], lines[j] = lines[j], lines[i]
        return b"\n".join(lines)

    def number(self, data: bytes) -> bytes:
        found = list(_NUMBER.finditer(data))
        if not found:
            return data
        m = self.rng.choice(found)
        return data[: m.start()] + self.rng.choice(SPECIAL_NUMBERS) + data[m.end() :]

    def unicode(self, data: bytes) -> bytes:
        k = self._pos(data)
        return data[:k] + self.rng.choice(ODD_TEXT).encode("utf-8") + data[k:]

    def long_line(self, data: bytes) -> bytes:
        k = self._pos(data)
        filler = self.rng.choice((b"1,", b"0 ", b"x", b"[", b"9"))
        return data[:k] + filler * self.rng.choice((1000, 20000)) + data[k:]

    def line_endings(self, data: bytes) -> bytes:
        return data.replace(b"\n", self.rng.choice((b"\r\n", b"\r", b"\n\n", b"\n  \n")))

    def json_nesting(self, data: bytes) -> bytes:
        choice = self.rng.randrange(5)
        brackets = [m.start() for m in re.finditer(rb"[\[\]{}]", data)]
        if choice == 0 or not brackets:  # wrap everything deeper
            depth = self.rng.choice((1, 2, 5, 1200))
            return b"[" * depth + data + b"]" * depth
        k = self.rng.choice(brackets)
        if choice == 1:  # drop a bracket
            return data[:k] + data[k + 1 :]
        if choice == 2:  # double one
            return data[:k] + data[k : k + 1] * 2 + data[k:]
        if choice == 3:  # a list becomes an object or the reverse
            swap = {b"[": b"{", b"]": b"}", b"{": b"[", b"}": b"]"}
            return data[:k] + swap[data[k : k + 1]] + data[k + 1 :]
        return data[:k] + b'{"poses": ' + data[k:] + b"}"  # an object around a part

    def yaml_nesting(self, data: bytes) -> bytes:
        lines = data.split(b"\n")
        i = self.rng.randrange(len(lines))
        choice = self.rng.randrange(6)
        if choice == 0:
            lines[i] = b"   " + lines[i]
        elif choice == 1:
            lines[i] = lines[i].lstrip()
        elif choice == 2:
            lines[i] = lines[i].replace(b": ", b":\n  - ", 1)
        elif choice == 3:
            lines.insert(i, self.rng.choice((b"nested: {a: 1}", b"seq:", b"  - 1", b"key: |", b"dup: 1", b"dup: 2")))
        elif choice == 4:
            lines[i] = re.sub(
                rb"(rows|cols): \d+",
                lambda m: m.group(1) + b": " + self.rng.choice((b"0", b"1", b"40000000000", b"-4", b"4.0")),
                lines[i],
            )
        else:
            lines[i] = re.sub(
                rb"dt: \w", b"dt: " + self.rng.choice((b"u", b"c", b"w", b"s", b"i", b"f", b"q", b"2d")), lines[i]
            )
        return b"\n".join(lines)


# -- judging one input ---------------------------------------------------------------------------


def check_series(s: Any) -> None:
    """A valid PoseSeries: at least one finite rigid transform, finite times of the same length."""
    assert isinstance(s, dio.PoseSeries)
    assert len(s) >= 1
    assert np.isfinite(s.poses).all()
    assert float(np.max(_core.rigiddefect(s.poses))) <= 1e-9
    if s.times is not None:
        assert s.times.shape == (len(s),) and np.isfinite(s.times).all()


def read_outcome(path: Path, reader: Callable[[Path], Any]) -> str:
    """``"ok"`` or ``"error"`` for one reader on one file; anything else raises (the test fails)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            got = reader(path)
        except DualQuatError as exc:
            text = str(exc)
            assert "\n" not in text and "\r" not in text, repr(text)
            if isinstance(exc, PoseFileError):
                assert exc.path == os.fspath(path), text
            return "error"
    for s in got if isinstance(got, tuple) else (got,):
        check_series(s)
    return "ok"


def cli_outcome(path: Path, out: Path, kind: str) -> str:
    """``dualquat convert IN OUT`` in-process: exit 0 and OUT written, or exit 3, one stderr line, no OUT."""
    stdout, stderr = io.StringIO(), io.StringIO()
    options = ["--from-format", "eth"] if kind == "eth" else []  # the one layout never detected
    with warnings.catch_warnings(), contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        warnings.simplefilter("error")
        code = main(["convert", str(path), str(out), *options])
    err = stderr.getvalue()
    if code == 0:
        assert out.is_file() and err == "", err
        out.unlink()
        return "ok"
    assert code == 3, (code, err)
    assert err.count("\n") == 1 and err.endswith("\n") and err.startswith("dualquat convert: error: "), repr(err)
    assert not out.exists()
    return "error"


@dataclass
class Tally:
    """Outcomes per seed layout."""

    counts: Counter[tuple[str, str]]

    def add(self, kind: str, outcome: str) -> None:
        self.counts[(kind, outcome)] += 1


def run(n_readers: int, n_cli: int, folder: Path, seed: int = 0) -> Tally:
    """Mutate the seed files `n_readers` times (each input through its reader and ``read_poses`` /
    ``read_pose_pairs``), and `n_cli` of them through ``dualquat convert`` as well."""
    fuzzer = Fuzzer(random.Random(seed))
    seeds = seed_files(seed)
    kinds = sorted(seeds)
    tally = Tally(Counter())
    every = max(1, n_readers // max(n_cli, 1)) if n_cli else 0
    for k in range(n_readers):
        kind = kinds[k % len(kinds)]
        ext, text = seeds[kind]
        data, ops = fuzzer.mutate(text.encode("utf-8"), kind)
        path = folder / f"input{ext}"
        path.write_bytes(data)
        try:
            auto = dio.read_pose_pairs if kind in PAIRS else dio.read_poses
            tally.add(kind, read_outcome(path, READERS[kind]))
            tally.add("auto", read_outcome(path, auto if kind != "eth" else lambda p: dio.read_poses(p, "eth")))
            if every and k % every == 0:
                tally.add("cli convert", cli_outcome(path, folder / "out.json", kind))
        except BaseException as exc:  # the input that broke the rule, for the failure message
            raise AssertionError(f"input {k} ({kind}, mutations {ops}) {data[:300]!r}...: {exc!r}") from exc
    return tally


# -- the test --------------------------------------------------------------------------------------


def test_seed_files_are_valid(tmp_path: Path) -> None:
    for kind, (ext, text) in seed_files().items():
        p = tmp_path / f"{kind}{ext}"
        p.write_text(text, encoding="utf-8")
        assert read_outcome(p, READERS[kind]) == "ok", kind
        assert cli_outcome(p, tmp_path / "out.json", kind) == "ok", kind


def test_fuzz_every_reader_and_convert(tmp_path: Path) -> None:
    tally = run(N_READER_INPUTS, N_CLI_INPUTS, tmp_path, seed=20240612)
    per_kind = Counter()
    for (kind, _), n in tally.counts.items():
        per_kind[kind] += n
    # every layout was tried about equally often, and the mutations left some files valid and broke others
    assert len(per_kind) == len(READERS) + 2
    assert all(n >= N_READER_INPUTS // len(READERS) for k, n in per_kind.items() if k in READERS)
    for kind in READERS:
        assert tally.counts[(kind, "ok")] > 0 and tally.counts[(kind, "error")] > 0, kind
    assert tally.counts[("cli convert", "ok")] > 0 and tally.counts[("cli convert", "error")] > 0
