"""Render a Mosquitto config from broker/'s templates with other ports, bind address and file paths."""

from __future__ import annotations

import argparse
import getpass
from collections.abc import Mapping
from pathlib import Path

BROKER_DIR = Path(__file__).resolve().parent
PRODUCTION_CONF = BROKER_DIR / "mosquitto.conf"
DEVELOPMENT_CONF = BROKER_DIR / "mosquitto.dev.conf"
CONSUMERS_CONF = BROKER_DIR / "mosquitto.consumers.conf"
PASSWD_NAME = "passwd"
ACL_NAME = "acl"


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


def with_consumers(development: str, *, ports: Mapping[int, int], host: str | None, accounts_dir: Path) -> str:
    """The rendered development config followed by the consumers' listener, reading ``accounts_dir``'s files.

    The broker keeps the user this runs as (who wrote those private files) when it is started as root.
    """
    files = {
        "user": getpass.getuser(),
        "password_file": str(accounts_dir / PASSWD_NAME),
        "acl_file": str(accounts_dir / ACL_NAME),
    }
    listener = render(CONSUMERS_CONF.read_text(encoding="utf-8"), ports=ports, host=host, values=files)
    return development + "\n" + listener


def _port_map(text: str) -> tuple[int, int]:
    template, sep, port = text.partition("=")
    if not sep or not template.isdigit() or not port.isdigit():
        raise argparse.ArgumentTypeError(f"a port mapping is TEMPLATE_PORT=PORT, not {text!r}")
    return int(template), int(port)


def main(argv: list[str] | None = None) -> int:
    """``python -m broker.conf``: write a rendered template (what the local stack starts Mosquitto with)."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--template", choices=("development", "production"), default="development")
    parser.add_argument("--port", type=_port_map, action="append", required=True, help="TEMPLATE_PORT=PORT")
    parser.add_argument("--host", help="bind every listener to this address")
    parser.add_argument("--out", type=Path, required=True, help="config file to write")
    parser.add_argument(
        "--consumers",
        type=Path,
        metavar="DIR",
        help=f"development only: add the consumers' listener, with {PASSWD_NAME} and {ACL_NAME} in DIR",
    )
    args = parser.parse_args(argv)
    if args.consumers is not None and args.template != "development":
        parser.error("--consumers extends the development template only")
    template = DEVELOPMENT_CONF if args.template == "development" else PRODUCTION_CONF
    ports = dict(args.port)
    text = render(template.read_text(encoding="utf-8"), ports=ports, host=args.host)
    if args.consumers is not None:
        text = with_consumers(text, ports=ports, host=args.host, accounts_dir=args.consumers)
    args.out.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
