"""Overload: the demo stack (``python -m services.stack``) with a third simulated camera, on more load than the
machine carries; the lag from capture to storage must stay bounded because each stage drops stale work.

The stack runs with its demo defaults (simulated uav1 and mast1, the harbour USVs, every service, the CoT
bridge) on free ports and a temporary run folder, plus the simulated ``uav2`` (the demo alone saturates two
cores, so a third camera makes it about twice what the machine carries). After the first fix is stored the
run lasts ``--duration`` seconds; then the simulated assets stop and the stack drains. A probe subscribed to
every localized fix (not shared) records what was published.

Keys: ``lag_p99_s`` and ``lag_slope_s_per_min`` (capture to stored, from the stored fixes' capture and store
times, after the first 10 % of the run; the slope is a least-squares line of lag over store time),
``dropped_stale`` (summed from the services' latest ``ServiceStatus``, per service in ``dropped_by_service``),
``lost_accepted`` (fixes the probe saw that are not in the store once the back end drained: the back end
acknowledges only what it stored, so this counts accepted fixes it lost; 0 expected), ``drained`` (whether the
back end's pending count reached 0 before the drain limit).

Run: .venv/bin/python -m bench.overload [--duration 600] [--quick]
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from pymongo import MongoClient  # noqa: E402

from bench.support.stored import stored_time  # noqa: E402
from services.stack.config import SIMULATED_ASSETS, default_children  # noqa: E402
from services.stack.servers import LOOPBACK, free_port  # noqa: E402
from shared.bus import Bus, BusSettings, Delivery  # noqa: E402
from shared.contracts.topics import Filters  # noqa: E402

logger = logging.getLogger(__name__)

EXTRA_ASSET = "uav2"
QUICK_DURATION_S = 30.0
WARMUP_FRACTION = 0.1
START_TIMEOUT_S = 300.0
"""Longest wait for the first stored fix (the stack prepares the simulated world first)."""
DRAIN_MAX_S = 90.0
STABLE_S = 10.0
"""The drain ends once the back end has nothing pending and the store gained nothing for this long."""
STATUS_INTERVAL_S = 2.0
STARTED = re.compile(r"(?:started|restarted) (?P<name>[A-Za-z0-9_-]+) \(pid (?P<pid>\d+)")
KEYS = (
    "lag_p99_s",
    "lag_slope_s_per_min",
    "dropped_stale",
    "lost_accepted",
    "dropped_by_service",
    "fixes_measured",
    "fixes_published",
    "drained",
    "duration_s",
    "cameras",
    "quick",
)
"""The keys of the JSON object this bench prints."""


def stack_config(ports: dict[str, int], run_dir: Path) -> dict[str, Any]:
    """The demo's children with uav2 added, on ``ports``; the simulated assets are not restarted once stopped."""
    children = []
    for child in default_children():
        data = child.model_dump(exclude_none=True)
        if child.name == "localization":
            cameras = json.loads(data["env"]["INUS_LOCALIZATION_CAMERAS"])
            cameras[f"{EXTRA_ASSET}/rgb"] = {"calibration_file": f"{{run_dir}}/sim/{EXTRA_ASSET}-rgb.json"}
            data["env"]["INUS_LOCALIZATION_CAMERAS"] = json.dumps(cameras)
        elif child.name == "backend":
            data["env"]["INUS_BACKEND_PORT"] = str(ports["backend"])
        elif child.name == "ingest":
            data["env"]["INUS_INGEST_WHEP_PORT"] = str(ports["whep"])
        if child.name in SIMULATED_ASSETS:
            data["env"]["INUS_SIM_WORLD_WHEP_BASE_URL"] = f"http://{LOOPBACK}:{ports['whep']}"
            data["restart"] = False
        children.append(data)
    uav2 = [sys.executable, "-m", "services.sim", "world", "--asset", EXTRA_ASSET]
    children.append(
        {
            "name": f"sim-{EXTRA_ASSET}",
            "command": uav2,
            "env": {"INUS_SIM_WORLD_WHEP_BASE_URL": f"http://{LOOPBACK}:{ports['whep']}"},
            "restart": False,
        }
    )
    return {
        "children": children,
        "mqtt_port": ports["mqtt"],
        "mongo_port": ports["mongo"],
        "run_dir": str(run_dir),
        "color": False,
        "tak_url": f"udp://{LOOPBACK}:{ports['tak']}",
    }


class Probe:
    """Ids of every localized fix published."""

    def __init__(self) -> None:
        self.ids: set[str] = set()
        self._lock = threading.Lock()

    def __call__(self, delivery: Delivery) -> None:
        with self._lock:
            self.ids.add(delivery.message.id)

    def snapshot(self) -> set[str]:
        with self._lock:
            return set(self.ids)


def _pending(port: int) -> int | None:
    """The back end's ingest pending count from /health; None when it does not answer."""
    try:
        with urllib.request.urlopen(f"http://{LOOPBACK}:{port}/health", timeout=5) as r:
            return int(json.load(r)["ingest_pending"])
    except (OSError, ValueError, KeyError):
        return None


def lag_figures(docs: list[dict[str, Any]], since: datetime) -> tuple[float | None, float | None, int]:
    """p99 of the capture-to-stored lag and its slope (s per minute of store time) of the fixes stored after
    ``since``, and how many there were."""
    points = []
    for d in docs:
        stored = stored_time(d["stored_at"])
        if stored >= since:
            points.append(
                ((stored - since).total_seconds() / 60.0, (stored - stored_time(d["capture_time"])).total_seconds())
            )
    if len(points) < 2:
        return None, None, len(points)
    lags = sorted(lag for _, lag in points)
    p99 = lags[min(len(lags) - 1, round(0.99 * (len(lags) - 1)))]
    mean_t = sum(t for t, _ in points) / len(points)
    mean_l = sum(lag for _, lag in points) / len(points)
    var_t = sum((t - mean_t) ** 2 for t, _ in points)
    slope = sum((t - mean_t) * (lag - mean_l) for t, lag in points) / var_t if var_t > 0 else 0.0
    return round(p99, 3), round(slope, 4), len(points)


def _missing(db: Any, ids: set[str]) -> int:
    found: set[str] = set()
    chunk = sorted(ids)
    for i in range(0, len(chunk), 500):
        found.update(d["_id"] for d in db["localized"].find({"_id": {"$in": chunk[i : i + 500]}}, {"_id": 1}))
    return len(ids - found)


def _wait(what: str, done: Any, timeout_s: float, stack: subprocess.Popen[bytes]) -> None:
    deadline = time.monotonic() + timeout_s
    while not done():
        if stack.poll() is not None:
            raise RuntimeError(f"the stack exited ({stack.returncode}) before {what}")
        if time.monotonic() > deadline:
            raise RuntimeError(f"no {what} within {timeout_s:.0f} s")
        time.sleep(1.0)


def run(duration_s: float) -> dict[str, Any]:
    """Start the stack, measure for ``duration_s`` after the first stored fix, drain, stop it."""
    ports = {name: free_port() for name in ("mqtt", "mongo", "backend", "whep", "tak")}
    with tempfile.TemporaryDirectory(prefix="inus-overload-") as tmp:
        run_dir = Path(tmp) / "run"
        config = Path(tmp) / "stack.json"
        config.write_text(json.dumps(stack_config(ports, run_dir)), encoding="utf-8")
        env = {**os.environ, "INUS_MQTT_STATUS_INTERVAL_S": str(STATUS_INTERVAL_S)}
        log_path = Path(tmp) / "stack.log"
        log = log_path.open("wb")
        stack = subprocess.Popen(
            [sys.executable, "-m", "services.stack", "--config", str(config)],
            cwd=ROOT,
            env=env,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        probe = Probe()
        bus = Bus(BusSettings(url=f"mqtt://{LOOPBACK}:{ports['mqtt']}"), service="bench", persistent=False)
        try:
            _wait("back end", lambda: _pending(ports["backend"]) is not None, START_TIMEOUT_S, stack)
            bus.subscribe(Filters.LOCALIZED, probe)
            bus.start()
            db: Any = MongoClient(f"mongodb://{LOOPBACK}:{ports['mongo']}", serverSelectionTimeoutMS=10_000)["inus"]
            _wait("stored fix", lambda: db["localized"].find_one({}, {"_id": 1}) is not None, START_TIMEOUT_S, stack)
            started = datetime.now(UTC)
            time.sleep(duration_s)
            _stop_producers(log_path)
            window_end = datetime.now(UTC)
            seen = probe.snapshot()
            drained = _drain(db, ports["backend"], stack)
            statuses = list(db["service_status"].find({}))
            docs = list(db["localized"].find({}, {"capture_time": 1, "stored_at": 1}))
            lost = _missing(db, seen)
        finally:
            bus.stop()
            _stop(stack)
            log.close()
    since = started + (window_end - started) * WARMUP_FRACTION
    in_window = [d for d in docs if stored_time(d["stored_at"]) <= window_end]
    p99, slope, fixes = lag_figures(in_window, since)
    by_service: dict[str, int] = {}
    for s in statuses:
        if "service" in s:
            by_service[s["service"]] = by_service.get(s["service"], 0) + int(s["dropped_stale"])
    return {
        "lag_p99_s": p99,
        "lag_slope_s_per_min": slope,
        "dropped_stale": sum(by_service.values()),
        "lost_accepted": lost,
        "dropped_by_service": by_service,
        "fixes_measured": fixes,
        "fixes_published": len(seen),
        "drained": drained,
        "duration_s": duration_s,
        "cameras": 3,
    }


def _stop_producers(log_path: Path) -> None:
    """SIGTERM to the simulated assets (their process groups, pids from the stack's log): no new frames."""
    names = {*SIMULATED_ASSETS, f"sim-{EXTRA_ASSET}"}
    for match in STARTED.finditer(log_path.read_text(encoding="utf-8", errors="replace")):
        if match["name"] in names:
            try:
                os.killpg(int(match["pid"]), signal.SIGTERM)
            except ProcessLookupError:
                logger.warning("%s (pid %s) had already exited", match["name"], match["pid"])


def _drain(db: Any, backend_port: int, stack: subprocess.Popen[bytes]) -> bool:
    """Wait (bounded) until the back end has nothing pending and the store stopped growing."""
    deadline = time.monotonic() + DRAIN_MAX_S
    last, since = -1, time.monotonic()
    while time.monotonic() < deadline and stack.poll() is None:
        count = db["localized"].count_documents({})
        if count != last:
            last, since = count, time.monotonic()
        elif _pending(backend_port) == 0 and time.monotonic() - since >= STABLE_S:
            return True
        time.sleep(1.0)
    return False


def _stop(stack: subprocess.Popen[bytes]) -> None:
    """SIGINT to the stack (it stops its children in order); SIGKILL to its group if it hangs."""
    if stack.poll() is None:
        stack.send_signal(signal.SIGINT)
        try:
            stack.wait(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(stack.pid, signal.SIGKILL)
            stack.wait()


def main() -> None:
    """Parse the arguments, run, print one JSON object."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=600.0, help="seconds measured after the first fix")
    parser.add_argument("--quick", action="store_true", help=f"{QUICK_DURATION_S:.0f} s (for the test suite)")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    result = run(QUICK_DURATION_S if args.quick else args.duration)
    print(json.dumps({**result, "quick": args.quick}))


if __name__ == "__main__":
    main()
