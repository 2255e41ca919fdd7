"""The seed walkthrough (examples/seed_walkthrough.py) prints every number the seed prints, verbatim."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "examples" / "seed_walkthrough.py"

T_ROWS = [
    "0.9363 -0.2896 -0.1987 100.0000",
    "0.2751 0.9564 -0.0978 200.0000",
    "0.2184 0.0370 0.9752 300.0000",
    "0 0 0 1.0000",
]
DQR_ROW = "0.9833 0.0343 -0.1060 0.1436 -12.6473 79.4277 96.2968 138.7740"
SCREW_LINE = "(0.98335 + 0.034271i + -0.10602j + 0.14357k) + ε(-12.6473 + 79.4277i + 96.2968j + 138.774k)"
HAND_EYE_LINE = "(0.80167 + 0.35057i + 0.41628j + 0.24727k) + ε(-70.4932 + 178.0779i + 108.9505j + -207.3512k)"
DQ3_LINE = "(-40 + 10i + 0j + 20k) + ε(-96 + 29i + 12j + 73k)"

# What the seed shows, block by block, in its order (the walkthrough adds "%%" section titles
# and blank lines between blocks, which are dropped before comparing).
SEED_OUTPUT = [
    # dqdisp(dq1); dqdisp(dqconj(dq1)); dqdisp(dq2); dqdisp(dq3);
    "(1 + 2i + 3j + 4k) + ε(5 + 6i + 7j + 8k)",
    # The seed typesets this line as "(1 - 2i - 3j - 4k) + ε(5 - 6i - 7j - 8k)", but the toolbox's
    # dqdisp prints "+ -" before every negative component, as in the seed's own "+ -0.10602j" and
    # "+ -207.3512k", and so does the library: the conjugate's numbers 1, -2, -3, -4, 5, -6, -7, -8
    # are checked in that format.
    "(1 + -2i + -3j + -4k) + ε(5 + -6i + -7j + -8k)",
    "(2 + 1i + 4j + 7k) + ε(1 + 2i + 3j + 1k)",
    DQ3_LINE,
    "dq3Scalar =",
    "-40 -96",
    "dq3Vect =",
    "10 29",
    "0 12",
    "20 73",
    DQ3_LINE,  # dqdisp(dq31)
    "T =",
    *T_ROWS,
    "dqR =",
    DQR_ROW,
    "dqR1 =",
    DQR_ROW,
    "ans =",  # dq2tform(dqR)
    *T_ROWS,
    SCREW_LINE,  # dqdisp(myDualQuat(dqrealQuadRT, dqvectQuadRT))
    "dqR =",  # "We can realize that we get exactly the previous value!!!"
    DQR_ROW,
    HAND_EYE_LINE,  # dqdisp(dqmultiply(dqA, dqR))
    HAND_EYE_LINE,  # dqdisp(dqmultiply(dqR, dqB))
    "ans =",  # dq2tform(dqR)
    *T_ROWS,
    "ans =",  # dq2tform(- dqR)
    *T_ROWS,
]


def load_walkthrough() -> ModuleType:
    spec = importlib.util.spec_from_file_location("seed_walkthrough", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def output() -> str:
    """The walkthrough's stdout, run as `python examples/seed_walkthrough.py`."""
    proc = subprocess.run(
        [sys.executable, str(SCRIPT)],
        capture_output=True,
        text=True,
        encoding="utf-8",
        env={**os.environ, "PYTHONIOENCODING": "utf-8"},  # the ε of dqdisp, whatever the locale
        check=False,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    return proc.stdout


def content_lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.strip() and not line.startswith("%%")]


def test_output_is_the_seeds_in_order(output: str) -> None:
    assert content_lines(output) == SEED_OUTPUT


@pytest.mark.parametrize(
    "text",
    [
        "(1 + 2i + 3j + 4k) + ε(5 + 6i + 7j + 8k)",
        "(2 + 1i + 4j + 7k) + ε(1 + 2i + 3j + 1k)",
        DQ3_LINE,
        "dq3Scalar =\n-40 -96\n",
        "dq3Vect =\n10 29\n0 12\n20 73\n",
        "T =\n" + "\n".join(T_ROWS) + "\n",
        "dqR =\n" + DQR_ROW + "\n",
        "dqR1 =\n" + DQR_ROW + "\n",
        "ans =\n" + "\n".join(T_ROWS) + "\n",
        SCREW_LINE,
        HAND_EYE_LINE + "\n" + HAND_EYE_LINE + "\n",
    ],
)
def test_output_contains_seed_text_verbatim(output: str, text: str) -> None:
    assert text in output


def test_counts(output: str) -> None:
    lines = output.splitlines()
    assert lines.count(DQ3_LINE) == 2  # dqdisp(dq3) and dqdisp(dq31)
    assert lines.count(HAND_EYE_LINE) == 2
    assert lines.count("ans =") == 3
    assert lines.count(DQR_ROW) == 3
    assert lines.count(T_ROWS[0]) == 4  # T, dq2tform(dqR), dq2tform(dqR), dq2tform(-dqR)


def test_conjugate_numbers(output: str) -> None:
    # dqdisp(dqconj(dq1)): the numbers 1, -2, -3, -4, 5, -6, -7, -8 in the library's "+ -" format
    # (the seed's typeset "(1 - 2i - 3j - 4k) + ε(5 - 6i - 7j - 8k)" writes the same numbers).
    assert "(1 + -2i + -3j + -4k) + ε(5 + -6i + -7j + -8k)" in output.splitlines()


def test_main_in_process(output: str, capsys: pytest.CaptureFixture[str]) -> None:
    module = load_walkthrough()
    assert module.main([]) == 0
    assert capsys.readouterr().out == output
