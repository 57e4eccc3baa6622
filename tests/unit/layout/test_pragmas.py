"""Formatter pragmas: a ``# fmt: skip`` or ``# fmt: off`` must say on its own line why the formatter is wrong there."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
FOLDERS = ("services", "shared", "evaluation", "training", "bench", "tests", "broker", "deploy")
BARE = re.compile(r"#\s*fmt:\s*(skip|off|on)\s*$")


def test_no_formatter_pragma_without_a_reason() -> None:
    bare = [
        f"{path.relative_to(ROOT)}:{n}"
        for folder in FOLDERS
        for path in sorted((ROOT / folder).rglob("*.py"))
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        if BARE.search(line)
    ]
    assert bare == []


def test_the_check_sees_a_bare_pragma() -> None:
    assert BARE.search("x = f(a,b)  # fmt: skip")
    assert not BARE.search("x = f(a,b)  # fmt: skip -- a table aligned by hand")
