"""Every benchmark in bench/ runs in its quick mode and prints one JSON object with the keys it declares.

The benches are found on disk (every ``bench/*.py`` but the package's ``__init__``; shared helpers live in
``bench/support/``), so a new one is covered without being listed here. Each declares the keys of its JSON
object once, as the module constant ``KEYS``; the test runs ``python -m bench.NAME --quick`` in a subprocess
and compares the last line of its output with them. Each key must also be covered by the figures table
(``bench/results/figures.py``: a direction, or shown on purpose), so a new key is not left unjudged.
"""

from __future__ import annotations

import importlib
import json
import os
import subprocess
import sys
from fnmatch import fnmatchcase
from pathlib import Path

import pytest

from bench.results.figures import ALWAYS_SHOWN, FIGURES, covered
from bench.results.runs import all_runs

ROOT = Path(__file__).resolve().parents[2]
BENCHES = sorted(p.stem for p in (ROOT / "bench").glob("*.py") if p.stem != "__init__")
QUICK_TIMEOUT_S = 420
"""Per bench: a hang, not a speed limit (quick modes take seconds of CPU; a loaded 2-core machine stretches them)."""

pytestmark = [pytest.mark.slow, pytest.mark.timeout(QUICK_TIMEOUT_S + 60)]


def declared_keys(name: str) -> tuple[str, ...]:
    """The bench's ``KEYS`` constant."""
    keys = getattr(importlib.import_module(f"bench.{name}"), "KEYS", None)
    assert isinstance(keys, tuple) and keys and all(isinstance(k, str) for k in keys), f"bench/{name}.py: no KEYS"
    assert len(set(keys)) == len(keys), f"bench/{name}.py: KEYS repeats a key"
    return keys


def test_benches_are_found() -> None:
    """Discovery sees the benches (an empty list would make every other test here vanish)."""
    assert {"bus", "backend", "e2e"} <= set(BENCHES)


@pytest.mark.parametrize("name", BENCHES)
def test_bench_keys_are_in_the_figures_table(name: str) -> None:
    """Every key the bench declares has a row in bench/results/figures.py, and every row names a declared key."""
    keys = declared_keys(name)
    for run in [r for r in all_runs(ROOT) if r.module == name]:
        assert run.name in FIGURES, f"bench/{name}.py: no entry {run.name!r} in bench/results/figures.py"
        missing = [k for k in keys if not covered(run.name, k)]
        assert not missing, f"{run.name}: keys {missing} have no direction and are not shown in figures.py"
        table = FIGURES[run.name]
        patterns = [f.path.split(".", 1)[0] for f in table.figures] + [*table.shown, *ALWAYS_SHOWN]
        stale = [p for p in patterns if not any(fnmatchcase(k, p) for k in keys)]
        assert not stale, f"{run.name}: figures.py names {stale}, which bench/{name}.py does not print"


@pytest.mark.parametrize("name", BENCHES)
def test_bench_runs_quick(name: str) -> None:
    """``python -m bench.NAME --quick`` exits 0 and its only JSON line, the last, has exactly the declared keys."""
    keys = declared_keys(name)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    try:
        done = subprocess.run(
            [sys.executable, "-m", f"bench.{name}", "--quick"],
            check=False,
            cwd=ROOT,
            env=env,
            capture_output=True,
            text=True,
            timeout=QUICK_TIMEOUT_S,
        )
    except subprocess.TimeoutExpired as exc:
        stderr = exc.stderr.decode(errors="replace") if isinstance(exc.stderr, bytes) else exc.stderr
        pytest.fail(f"bench.{name} --quick ran past {QUICK_TIMEOUT_S} s; stderr:\n{stderr}")
    assert done.returncode == 0, f"bench.{name} --quick exited {done.returncode}:\n{done.stderr[-4000:]}"
    lines = [line for line in done.stdout.splitlines() if line.strip()]
    assert lines, f"bench.{name} printed nothing"
    objects = [k for k, line in enumerate(lines) if _is_json_object(line)]
    assert objects == [len(lines) - 1], f"bench.{name}: JSON objects on lines {objects} of {len(lines)}"
    result = json.loads(lines[-1])
    missing, extra = set(keys) - set(result), set(result) - set(keys)
    assert not missing and not extra, f"bench.{name}: missing keys {sorted(missing)}, undeclared {sorted(extra)}"
    assert result["quick"] is True, f"bench.{name} did not run in its quick mode"


def _is_json_object(line: str) -> bool:
    try:
        return isinstance(json.loads(line), dict)
    except ValueError:
        return False
