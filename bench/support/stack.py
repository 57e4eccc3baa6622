"""``python -m services.stack`` as ``make demo`` starts it, on free ports and a temporary run folder."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import threading
import urllib.error
import urllib.request
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from bench.support.polling import wait_until
from services.stack.servers import free_port

ROOT = Path(__file__).resolve().parents[2]
ADMIN_PASSWORD = "bench-stack-admin-pass-9"


@dataclass
class RunningStack:
    """The stack's workstation URL, the admin's password and the stack's output so far."""

    url: str
    password: str
    process: subprocess.Popen[str]
    lines: list[str] = field(default_factory=list)

    def tail(self, n: int = 40) -> str:
        """The last lines of the stack's output."""
        return "\n".join(self.lines[-n:])


def _read(process: subprocess.Popen[str], lines: list[str]) -> None:
    assert process.stdout is not None
    for line in process.stdout:
        lines.append(line.rstrip())


def _healthy(stack: RunningStack) -> bool:
    if stack.process.poll() is not None:
        raise RuntimeError("the stack exited:\n" + stack.tail())
    try:
        with urllib.request.urlopen(stack.url + "/health", timeout=5) as res:
            return bool(res.status == 200)
    except (urllib.error.URLError, OSError):
        return False


@contextlib.contextmanager
def demo_stack(run_dir: Path, timeout_s: float = 300.0) -> Iterator[RunningStack]:
    """The demo's defaults; only the ports, the run folder and the admin password are set here."""
    port = free_port()
    env = {
        **os.environ,
        "INUS_BACKEND_PORT": str(port),
        "INUS_BACKEND_ADMIN_PASSWORD": ADMIN_PASSWORD,
        "INUS_STACK_MQTT_PORT": "0",
        "INUS_STACK_MONGO_PORT": "0",
        "INUS_INGEST_WHEP_PORT": str(free_port()),
        "INUS_STACK_RUN_DIR": str(run_dir),
        "PYTHONUNBUFFERED": "1",
    }
    process = subprocess.Popen(
        [sys.executable, "-m", "services.stack"],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    stack = RunningStack(f"http://127.0.0.1:{port}", ADMIN_PASSWORD, process)
    threading.Thread(target=_read, args=(process, stack.lines), daemon=True).start()
    try:
        if not wait_until(lambda: _healthy(stack), timeout=timeout_s, step=0.5):
            raise RuntimeError(f"the back end was not healthy after {timeout_s:g} s:\n" + stack.tail())
        yield stack
    finally:
        os.killpg(process.pid, signal.SIGTERM)
        try:
            process.wait(60)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(10)
