"""Run one bench in a subprocess and record what it printed with how, when and on what it ran.

The bench's output goes on to the terminal as it comes (a full run takes minutes); its last stdout line must
be one JSON object. A bench that exits non-zero, runs past its time limit or prints no JSON object is
recorded as failed, with the tail of what it wrote.
"""

from __future__ import annotations

import json
import os
import shlex
import signal
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import IO, Any

from bench.results import ROOT, store
from bench.results.runs import Run

ERROR_TAIL_LINES = 40
ERROR_TAIL_CHARS = 4000
KILL_GRACE_S = 10.0


def utc_now() -> str:
    """The time now in UTC, ISO 8601 to the second."""
    return datetime.now(UTC).replace(microsecond=0).isoformat().replace("+00:00", "Z")


def load_average() -> list[float]:
    """The machine's 1, 5 and 15-minute load averages."""
    return [round(x, 2) for x in os.getloadavg()]


def git_commit(root: Path = ROOT) -> tuple[str | None, bool]:
    """(HEAD's commit, whether tracked files differ from it); (None, False) outside a git checkout."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True)
        changed = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
        )
    except (OSError, subprocess.CalledProcessError):
        return None, False
    return head.stdout.strip(), bool(changed.stdout.strip())


def shown_command(argv: list[str], root: Path = ROOT) -> str:
    """The command as a developer would type it in the repository root (the interpreter relative to it)."""
    python = Path(argv[0])
    shown = os.path.relpath(python, root) if python.is_relative_to(root) else "python"
    return shlex.join([shown, *argv[1:]])


def _pump(stream: IO[str], keep: Callable[[str], None], echo: IO[str] | None) -> None:
    for line in stream:
        keep(line)
        if echo is not None:
            echo.write(line)
            echo.flush()


def _stop(proc: subprocess.Popen[str]) -> None:
    """End the bench and what it started (its own process group): SIGTERM, then SIGKILL after a grace."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=KILL_GRACE_S)
            return
        except subprocess.TimeoutExpired:
            continue


def last_json_object(lines: list[str]) -> dict[str, Any] | None:
    """The last non-empty line parsed as a JSON object, or None when it is not one."""
    text = [line for line in lines if line.strip()]
    if not text:
        return None
    try:
        value = json.loads(text[-1])
    except ValueError:
        return None
    return value if isinstance(value, dict) else None


def run_bench(
    run: Run, *, quick: bool, timeout_s: float, root: Path = ROOT, echo: IO[str] | None = sys.stderr
) -> dict[str, Any]:
    """Run ``run`` in ``root`` and return its results entry (``status`` ``ok`` with ``result``, else ``failed``
    with ``error``: what went wrong and the tail of its output)."""
    argv = run.argv(sys.executable, quick=quick)
    commit, dirty = git_commit(root)
    entry: dict[str, Any] = {
        "command": shown_command(argv, root),
        "quick": quick,
        "started_utc": utc_now(),
        "load_before": load_average(),
        "cpus": os.cpu_count(),
        "commit": commit,
        "dirty": dirty,
    }
    out: list[str] = []
    err: deque[str] = deque(maxlen=ERROR_TAIL_LINES)
    began = time.monotonic()
    env = {**os.environ, "PYTHONPATH": str(root)}
    proc = subprocess.Popen(
        argv, cwd=root, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    assert proc.stdout is not None and proc.stderr is not None
    pumps = [
        threading.Thread(target=_pump, args=(proc.stdout, out.append, echo), daemon=True),
        threading.Thread(target=_pump, args=(proc.stderr, err.append, echo), daemon=True),
    ]
    for pump in pumps:
        pump.start()
    timed_out = False
    try:
        proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        timed_out = True
        _stop(proc)
    for pump in pumps:
        pump.join(timeout=KILL_GRACE_S)
    entry.update(
        finished_utc=utc_now(),
        wall_s=round(time.monotonic() - began, 1),
        load_after=load_average(),
        returncode=proc.returncode,
    )
    result = last_json_object(out)
    if timed_out:
        problem = f"ran past its limit of {timeout_s:g} s"
    elif proc.returncode != 0:
        problem = f"exited {proc.returncode}"
    elif result is None:
        problem = "its last line is not a JSON object"
    else:
        return {"status": "ok", **entry, "result": result}
    tail = "".join(err) + ("".join(out[-5:]) if result is None else "")
    return {"status": "failed", **entry, "error": f"{problem}\n{tail[-ERROR_TAIL_CHARS:]}"}


def run_all(
    runs: Sequence[Run],
    latest: Path,
    *,
    quick: bool,
    timeout_s: float,
    root: Path = ROOT,
    echo: IO[str] | None = sys.stderr,
) -> list[str]:
    """Run each in turn, merging each entry into ``latest`` as it finishes (an interrupted run keeps the ones
    done); a failure does not stop the others. Returns the names of those that failed."""
    failed = []
    for run in runs:
        if echo is not None:
            print(f"== {run.name}", file=echo, flush=True)
        entry = run_bench(run, quick=quick, timeout_s=timeout_s, root=root, echo=echo)
        store.save(latest, store.merge(store.load(latest), {run.name: entry}))
        if echo is not None:
            print(f"== {run.name}: {entry['status']} in {entry['wall_s']} s ({entry['command']})", file=echo)
            if entry["status"] != "ok":
                print(entry["error"], file=echo, flush=True)
        if entry["status"] != "ok":
            failed.append(run.name)
    return failed
