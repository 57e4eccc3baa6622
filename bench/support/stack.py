"""``python -m services.stack`` as ``make demo`` starts it, on free ports and a temporary run folder; the admin's
login is the one the back end prints."""

from __future__ import annotations

import contextlib
import os
import re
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
UNSET = ("INUS_BACKEND_ADMIN_PASSWORD", "INUS_BACKEND_ADMIN_PASSWORD_FILE", "MQTT_URL", "MONGO_URI", "INUS_MODE")
"""Settings of the calling environment that would make the stack differ from the demo's."""
LOGIN_LINE_TIMEOUT_S = 60.0
"""From a healthy back end to its workstation line in the stack's output (the line follows at once; a saturated
machine may hold up the stack's relay of it)."""
WORKSTATION_LINE = re.compile(r"INUS workstation: (\S+)  login: (\S+) / (\S+)$")


@dataclass
class RunningStack:
    """The stack's workstation URL, the admin's login (as printed) and the stack's output so far."""

    url: str
    process: subprocess.Popen[str]
    lines: list[str] = field(default_factory=list)
    username: str = ""
    password: str = ""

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


def _login_line(stack: RunningStack) -> re.Match[str] | None:
    return next((m for line in list(stack.lines) if (m := WORKSTATION_LINE.search(line))), None)


@contextlib.contextmanager
def demo_stack(run_dir: Path, timeout_s: float = 300.0) -> Iterator[RunningStack]:
    """The demo's defaults; only the ports and the run folder are set here."""
    port = free_port()
    env = {
        **{k: v for k, v in os.environ.items() if k not in UNSET},
        "INUS_BACKEND_PORT": str(port),
        "INUS_STACK_MQTT_PORT": "0",
        "INUS_STACK_MQTT_CONSUMER_PORT": "0",
        "INUS_STACK_MONGO_PORT": "0",
        "INUS_STACK_FREE_UDP_PORTS": "1",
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
    stack = RunningStack(f"http://127.0.0.1:{port}", process)
    threading.Thread(target=_read, args=(process, stack.lines), daemon=True).start()
    try:
        if not wait_until(lambda: _healthy(stack), timeout=timeout_s, step=0.5):
            raise RuntimeError(f"the back end was not healthy after {timeout_s:g} s:\n" + stack.tail())
        printed = wait_until(lambda: _login_line(stack), timeout=LOGIN_LINE_TIMEOUT_S, step=0.2)
        if printed is None:
            raise RuntimeError("the back end printed no workstation line:\n" + stack.tail())
        if printed[1] != stack.url:
            raise RuntimeError(f"the back end printed {printed[1]}, not the workstation's {stack.url}")
        stack.username, stack.password = printed[2], printed[3]
        yield stack
    finally:
        os.killpg(process.pid, signal.SIGTERM)
        try:
            process.wait(60)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(10)
