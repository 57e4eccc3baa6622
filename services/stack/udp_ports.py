"""The UDP ports ingest listens on in the stack: the described ones where free, else free ones.

A second stack on one host (a test run beside ``make demo``) would otherwise bind the demo's video and MAVLink
ports again and receive the other stack's simulated streams. The stack picks each port once per run, tells the
simulated assets through ``{udp:NAME}`` in their described settings, and gives ingest a copy of its asset file
with the moved ports in place of the described ones.
"""

from __future__ import annotations

import logging
import re
import socket
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

logger = logging.getLogger(__name__)

UDP_REF = re.compile(r"\{udp:([a-z0-9-]+)\}")
"""A described port's number inside a setting's value (``{udp:demo-uav1-video}``)."""
LISTENING_KINDS = frozenset({"mpegts_udp", "mavlink_udp"})
"""Asset-file entries (camera sources, telemetry) whose ``port`` ingest binds."""
MOVED_ASSETS_FILE = "assets.moved-ports.yaml"
PATH_KEYS = frozenset({"path", "folder", "calibration"})
"""Asset-file keys that hold a path relative to the file's folder (services/ingest/assets.py)."""


def udp_port_free(port: int, host: str = "0.0.0.0") -> bool:
    """Whether nothing is bound to UDP ``port`` (a bind without SO_REUSEADDR fails where anything is)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        try:
            sock.bind((host, port))
        except OSError:
            return False
    return True


def free_udp_port(host: str = "0.0.0.0") -> int:
    """A UDP port that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind((host, 0))
        return int(sock.getsockname()[1])


@dataclass(frozen=True, slots=True)
class UdpPorts:
    """This run's port per described UDP port name, and which described numbers moved where."""

    ports: dict[str, int]
    moved: dict[int, int]

    def expand(self, value: str) -> str:
        """``value`` with every ``{udp:NAME}`` replaced by this run's port (KeyError for an unknown name)."""
        return UDP_REF.sub(lambda m: str(self.ports[m.group(1)]), value)


def choose_udp_ports(described: dict[str, int], *, always_free: bool = False) -> UdpPorts:
    """Each described port if it is free (and ``always_free`` is off), else a free one, logged."""
    ports: dict[str, int] = {}
    moved: dict[int, int] = {}
    for name, port in described.items():
        if not always_free and udp_port_free(port):
            ports[name] = port
            continue
        while (chosen := free_udp_port()) in ports.values():
            continue
        ports[name] = moved[port] = chosen
        if not always_free:
            logger.warning("UDP port %d (%s) is taken, by another stack perhaps; this one uses %d", port, name, chosen)
    return UdpPorts(ports, moved)


def _move(node: Any, moved: dict[int, int]) -> Any:
    """The asset file's data with the ``port`` of each listening entry moved."""
    if isinstance(node, list):
        return [_move(item, moved) for item in node]
    if not isinstance(node, dict):
        return node
    out = {key: _move(value, moved) for key, value in node.items()}
    if out.get("kind") in LISTENING_KINDS and out.get("port") in moved:
        out["port"] = moved[out["port"]]
    return out


def move_asset_ports(assets_file: Path, moved: dict[int, int], run_dir: Path) -> Path:
    """``assets_file`` itself when nothing moved, else a copy in ``run_dir`` listening on the moved ports.

    Relative paths in the file (calibrations, recorded files) are made absolute, since the copy lies elsewhere.
    """
    if not moved:
        return assets_file
    data = yaml.safe_load(assets_file.read_text(encoding="utf-8"))
    copy = _move(_absolute_paths(data, assets_file.resolve().parent), moved)
    out = run_dir / MOVED_ASSETS_FILE
    header = f"# {assets_file} with UDP ports {moved} moved (taken on this host); written by the stack\n"
    out.write_text(header + yaml.safe_dump(copy, sort_keys=False), encoding="utf-8")
    return out


def _absolute_paths(node: Any, folder: Path) -> Any:
    if isinstance(node, list):
        return [_absolute_paths(item, folder) for item in node]
    if not isinstance(node, dict):
        return node
    out: dict[str, Any] = {}
    for key, value in node.items():
        if key in PATH_KEYS and isinstance(value, str) and not Path(value).is_absolute() and "://" not in value:
            out[key] = str(folder / value)
        else:
            out[key] = _absolute_paths(value, folder)
    return out
