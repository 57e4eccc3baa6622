"""How to run the embedded servers: mosquitto (dev config), nx-27017; ports and readiness probes."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
from collections.abc import Collection
from pathlib import Path

from services.stack.platform import account_variable

LOOPBACK = "127.0.0.1"
_SBIN = ("/usr/sbin", "/usr/local/sbin", "/sbin")
NX_CHATTER = " - INFO - "  # nx-27017 logs every command at INFO; the stack shows its warnings only


class ServerUnavailable(RuntimeError):
    """A server that the stack needs cannot be started here."""


def free_port(host: str = LOOPBACK) -> int:
    """A TCP port that was free a moment ago (the caller must cope with a race)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind((host, 0))
        return int(sock.getsockname()[1])


def port_open(host: str, port: int, timeout_s: float = 0.2) -> bool:
    """Whether something accepts TCP connections on ``host:port``."""
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            return True
    except OSError:
        return False


def pick_port(wanted: int, host: str = LOOPBACK, exclude: Collection[int] = ()) -> int:
    """``wanted`` when it is free, else (or when 0) a free one; never one of ``exclude`` (ports just picked, or
    promised to a child that has not bound them yet)."""
    if wanted and wanted not in exclude and not port_open(host, wanted):
        return wanted
    while (port := free_port(host)) in exclude:
        continue
    return port


MOSQUITTO_MISSING = (
    "no MQTT broker: the platform speaks MQTT v5 and needs Mosquitto; install the Debian package mosquitto"
    " (apt-get install mosquitto), or point MQTT_URL at a running broker"
)


def find_mosquitto(name: str = "mosquitto") -> str | None:
    """Path of the Mosquitto binary ``name`` (a path, or a name also looked for in sbin directories), or None."""
    path = os.pathsep.join([os.environ.get("PATH", ""), *_SBIN])
    return shutil.which(name, path=path)


def find_nx() -> str:
    """Path of the ``nx-27017`` server next to this interpreter, or on PATH."""
    beside = Path(sys.executable).with_name("nx-27017")
    if beside.exists():
        return str(beside)
    found = shutil.which("nx-27017")
    if found is None:
        raise ServerUnavailable("nx-27017 is not installed (pip install nx-27017) and MONGO_URI is unset")
    return found


CONSUMERS_TEMPLATE_PORT = 1884
"""The consumers' listener's port in broker/mosquitto.consumers.conf (rewritten to the one the stack picks)."""
ACCOUNT_ROLES = ("asset", "service", "backend", "readonly", "bridge")
"""The broker's account roles (broker/accounts.py reads ``INUS_BROKER_<ROLE>_USERS`` for each)."""


def consumer_accounts(out: Path, passwords: dict[str, str]) -> None:
    """Write the password file and ACL of read-only accounts ``passwords`` (user -> password) into ``out``."""
    env = {key: value for key, value in os.environ.items() if not key.startswith("INUS_BROKER_")}
    env |= {f"INUS_BROKER_{role.upper()}_USERS": "" for role in ACCOUNT_ROLES}
    env["INUS_BROKER_READONLY_USERS"] = " ".join(passwords)
    env |= {account_variable(user): password for user, password in passwords.items()}
    tool = [sys.executable, "-m", "broker.prepare", "--out", str(out), "--mode", "development", "--no-tls"]
    done = subprocess.run(tool, env=env, capture_output=True, text=True, timeout=60, check=False)
    if done.returncode != 0:
        raise ServerUnavailable(f"the consumers' broker accounts were refused: {done.stderr.strip()}")


def mosquitto_dev_command(
    binary: str, port: int, run_dir: Path, consumers: tuple[int, Path] | None = None
) -> list[str]:
    """Write the development config for ``port`` into ``run_dir`` and return the command that runs it.

    ``consumers``: also the consumers' listener, on that port, with the account files in that folder.
    """
    conf = run_dir / "mosquitto.dev.conf"
    render = [sys.executable, "-m", "broker.conf", "--port", f"1883={port}", "--host", LOOPBACK, "--out", str(conf)]
    if consumers is not None:
        render += ["--port", f"{CONSUMERS_TEMPLATE_PORT}={consumers[0]}", "--consumers", str(consumers[1])]
    subprocess.run(render, check=True, timeout=30)  # the broker's own renderer, run as a tool like mosquitto itself
    return [binary, "-c", str(conf)]


def nx_command(binary: str, port: int, data_dir: Path) -> list[str]:
    """Command that runs nx-27017 with one SQLite file per database (isolated databases) on ``port``."""
    data_dir.mkdir(parents=True, exist_ok=True)
    return [
        binary,
        "--data-dir",
        str(data_dir),
        "--host",
        LOOPBACK,
        "-p",
        str(port),
        "--log-file",
        str(data_dir / "nx-27017.log"),
        "--pid-file",
        str(data_dir / "nx-27017.pid"),
    ]


def mongo_ping(uri: str, timeout_s: float = 0.5) -> bool:
    """Whether a MongoDB-protocol server at ``uri`` answers ``ping``."""
    from pymongo import MongoClient
    from pymongo.errors import PyMongoError

    client: MongoClient[dict[str, object]] = MongoClient(
        uri, serverSelectionTimeoutMS=int(timeout_s * 1000), connectTimeoutMS=int(timeout_s * 1000)
    )
    try:
        client.admin.command("ping")
        return True
    except PyMongoError:
        return False
    finally:
        client.close()
