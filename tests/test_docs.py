"""The docs: every example of docs/tutorial.md runs as a doctest, and docs/api.md is up to date.

The tutorial's examples are its ```pycon blocks.  They run in order as one doctest
(the blocks share their names, as a reader's session would), with ELLIPSIS and
NORMALIZE_WHITESPACE; a failure shows doctest's report with the tutorial's line numbers.
"""

from __future__ import annotations

import doctest
import io
import re
import subprocess
import sys
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"
TUTORIAL = DOCS / "tutorial.md"
BUILD_API = DOCS / "build_api.py"
INDEX = DOCS / "index.md"

#: The tutorial has more examples than this; an empty or truncated file cannot pass.
MIN_EXAMPLES = 200

OPTIONS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE

FENCE = re.compile(r"^\s*(`{3,}|~{3,})\s*([\w+-]*)")

#: Pages the docs link to that another change adds (the hand-eye guide).
PENDING_PAGES = {"handeye.md"}


def pycon_text(markdown: str) -> str:
    """The ```pycon blocks of `markdown`, every other line blanked so that line numbers stay the file's."""
    lines = markdown.splitlines()
    keep = [""] * len(lines)
    fence: str | None = None
    pycon = False
    for n, line in enumerate(lines):
        match = FENCE.match(line)
        if fence is None:
            if match:
                fence, pycon = match.group(1), match.group(2) == "pycon"
        elif match and match.group(1).startswith(fence) and not match.group(2):
            fence = None
        elif pycon:
            keep[n] = line
    assert fence is None, f"{TUTORIAL.name}: a code block is not closed"
    return "\n".join(keep) + "\n"


def outside_pycon(markdown: str) -> list[str]:
    """Lines starting with '>>>' outside the pycon blocks: examples that would silently not run."""
    kept = pycon_text(markdown).splitlines()
    return [
        line for line, k in zip(markdown.splitlines(), kept, strict=True) if line.lstrip().startswith(">>>") and not k
    ]


@pytest.fixture(scope="module")
def tutorial() -> str:
    return TUTORIAL.read_text(encoding="utf-8")


def test_tutorial_examples_pass(tutorial: str) -> None:
    test = doctest.DocTestParser().get_doctest(pycon_text(tutorial), {}, TUTORIAL.name, str(TUTORIAL), 0)
    report = io.StringIO()
    runner = doctest.DocTestRunner(optionflags=OPTIONS)
    failed, attempted = runner.run(test, out=report.write, clear_globs=True)
    assert failed == 0, f"{failed} of {attempted} tutorial examples failed:\n{report.getvalue()}"
    assert attempted >= MIN_EXAMPLES, f"only {attempted} examples ran (expected at least {MIN_EXAMPLES})"


def test_every_example_is_in_a_pycon_block(tutorial: str) -> None:
    assert outside_pycon(tutorial) == []


def test_pycon_text_keeps_line_numbers() -> None:
    text = "intro\n```pycon\n>>> 1 + 1\n2\n```\n```python\n>>> 'not run'\n```\n"
    assert pycon_text(text).splitlines() == ["", "", ">>> 1 + 1", "2", "", "", "", ""]
    assert outside_pycon(text) == [">>> 'not run'"]


def run_build_api(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, str(BUILD_API), *args],
        capture_output=True,
        text=True,
        encoding="utf-8",
        cwd=DOCS.parent,
        check=False,
        timeout=300,
    )


def test_api_reference_is_up_to_date() -> None:
    proc = run_build_api("--check")
    assert proc.returncode == 0, proc.stderr + proc.stdout


def test_api_check_detects_a_stale_file(tmp_path: Path) -> None:
    out = tmp_path / "api.md"
    assert run_build_api("--output", str(out)).returncode == 0
    assert out.read_text(encoding="utf-8") == (DOCS / "api.md").read_text(encoding="utf-8")
    assert run_build_api("--check", "--output", str(out)).returncode == 0
    out.write_text(out.read_text(encoding="utf-8") + "stale\n", encoding="utf-8")
    proc = run_build_api("--check", "--output", str(out))
    assert proc.returncode == 1
    assert "out of date" in proc.stderr


@pytest.mark.parametrize("page", ["index.md", "tutorial.md"])
def test_relative_links_resolve(page: str) -> None:
    text = (DOCS / page).read_text(encoding="utf-8")
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    local = [t for t in targets if "://" not in t and not t.startswith("mailto:")]
    assert local, f"{page} links to nothing"
    missing = [t for t in local if not (DOCS / t).exists() and Path(t).name not in PENDING_PAGES]
    assert missing == []
