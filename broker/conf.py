"""Render a Mosquitto config from broker/'s templates with other ports, bind address and file paths."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

BROKER_DIR = Path(__file__).resolve().parent
PRODUCTION_CONF = BROKER_DIR / "mosquitto.conf"
DEVELOPMENT_CONF = BROKER_DIR / "mosquitto.dev.conf"


def listener_ports(template: str) -> list[int]:
    """The ports of the template's ``listener`` lines, in order."""
    return [int(line.split()[1]) for line in template.splitlines() if line.split()[:1] == ["listener"]]


def render(
    template: str,
    *,
    ports: Mapping[int, int],
    host: str | None = None,
    values: Mapping[str, str] | None = None,
) -> str:
    """Map every listener's port through ``ports`` (and bind it to ``host``); replace directive values.

    ``values`` maps a directive (``password_file``, ``persistence_location``...) to its new value for
    every line that sets it. A listener without a port in ``ports``, or a value for a directive the
    template never sets, is an error rather than a silent no-op.
    """
    values = dict(values or {})
    unused = set(values)
    out: list[str] = []
    for line in template.splitlines():
        words = line.split()
        if not words or words[0].startswith("#"):
            out.append(line)
            continue
        key = words[0]
        if key == "listener":
            port = int(words[1])
            if port not in ports:
                raise ValueError(f"no port given for listener {port}")
            bind = host if host is not None else (words[2] if len(words) > 2 else None)
            out.append(f"listener {ports[port]}" + (f" {bind}" if bind else ""))
        elif key in values:
            out.append(f"{key} {values[key]}")
            unused.discard(key)
        else:
            out.append(line)
    if unused:
        raise ValueError(f"the template never sets {sorted(unused)}")
    return "\n".join(out) + "\n"
