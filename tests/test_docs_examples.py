"""The documentation's Python examples run, and the values their comments state are true.

Every ```` ```python ```` block of README.md and of ``docs/*.md`` (the pages of the
documentation site) is executed, the blocks of one page in order in one namespace (a later
block may use what an earlier one defined), each page in a temporary working directory
(examples that write files write there). A top-level ``print(...)`` line whose comment
holds numbers (``print(m["f0"], m["oq"])  # 127.46 Hz, 86.3 %``) states what it prints:
the k-th number of the comment must equal the k-th number printed, rounded to the
comment's decimals. Envs and vector envs the examples leave open are closed.

A block that should not run in the test suite (a training run of minutes on a cluster, say)
is preceded by a line ``<!-- not run: <reason> -->``, invisible on the site; the reason must
name the test that runs the same calls, so none is skipped silently.
"""
from __future__ import annotations

import builtins
import contextlib
import io
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"^(?:(<!-- not run: [^\n]*-->)\n)?```python\n(.*?)^```", re.S | re.M)
NUMBER = re.compile(r"[-−]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")


def _blocks(page: Path, skipped: bool = False) -> list[str]:
    """The page's Python blocks to run (``skipped``: the reasons of those marked not run)."""
    found = BLOCK.findall(page.read_text(encoding="utf-8"))
    return [note for note, _ in found if note] if skipped else [code for note, code in found if not note]


def _stated(line: str) -> list[str]:
    """Numbers of the comment of a top-level print line (as written), else []."""
    if not line.startswith("print(") or "#" not in line:
        return []
    return NUMBER.findall(line.split("#", 1)[1])


def _agrees(stated: str, printed: float) -> bool:
    value = float(stated.replace("−", "-"))
    mantissa = stated.lower().split("e")[0]
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    if "e" in stated.lower():
        exp = int(stated.lower().split("e")[1])
        tol = 0.5 * 10.0 ** (exp - decimals)
    else:
        tol = 0.5 * 10.0 ** (-decimals)
    return abs(printed - value) <= tol * (1 + 1e-9)


def _close_all(ns: dict):
    for v in list(ns.values()):
        close = getattr(v, "close", None)
        if callable(close) and hasattr(v, "step"):
            with contextlib.suppress(Exception):
                close()


def test_every_page_is_collected():
    assert (ROOT / "README.md") in PAGES and len(PAGES) > 5
    assert sum(len(_blocks(p)) for p in PAGES) >= 5


def test_blocks_not_run_name_the_test_that_runs_them():
    for page in PAGES:
        for note in _blocks(page, skipped=True):
            test = re.search(r"tests/(test_\w+\.py)", note)
            assert test and (ROOT / "tests" / test.group(1)).is_file(), f"{page.name}: {note}"


@pytest.mark.parametrize("page", [p for p in PAGES if _blocks(p)], ids=lambda p: p.name)
def test_page_examples_run(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    ns: dict = {"__name__": "__docs_example__"}
    checked = 0
    try:
        for b, code in enumerate(_blocks(page)):
            lines = code.splitlines()
            printed: dict[int, list[str]] = {}
            current = [None]

            def _print(*args, **kwargs):
                buf = io.StringIO()
                builtins.print(*args, **{**kwargs, "file": buf})
                printed.setdefault(current[0], []).append(buf.getvalue())

            src = []
            for i, line in enumerate(lines):
                if line.startswith("print("):
                    src.append(f"__line__[0] = {i}; {line}")
                else:
                    src.append(line)
            ns["__line__"] = current
            ns["print"] = _print
            exec(compile("\n".join(src), f"{page.name}[block {b}]", "exec"), ns)
            for i, line in enumerate(lines):
                stated = _stated(line)
                if not stated:
                    continue
                out = "".join(printed.get(i, []))
                got = [float(x.replace("−", "-")) for x in NUMBER.findall(out)]
                assert len(got) >= len(stated), f"{page.name} block {b} line {i + 1}: printed {out!r}"
                for k, s in enumerate(stated):
                    assert _agrees(s, got[k]), (f"{page.name} block {b} line {i + 1}: the comment says "
                                                f"{s}, the example printed {got[k]!r} ({out.strip()!r})")
                    checked += 1
    finally:
        _close_all(ns)
    if any(_stated(line) for code in _blocks(page) for line in code.splitlines()):
        assert checked > 0


def test_agreement_rule():
    assert _agrees("127.46", 127.4649) and not _agrees("127.46", 127.47)
    assert _agrees("1.49e-6", 1.4949e-6) and not _agrees("1.49e-6", 1.51e-6)
    assert _agrees("-0.0995", -0.09951) and _agrees("−0.0995", -0.09949)
    assert _agrees("5.20", 5.2034) and not _agrees("32.5", 32.6)
