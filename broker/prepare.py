"""Prepare the production broker's secrets directory: password file, ACL and (if missing) a TLS certificate.

Run ``python -m broker.prepare --out DIR`` (the compose service ``broker-init`` does, into the volume the
broker mounts as /mosquitto/secrets). Exits 2, naming what is wrong, when accounts are refused.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from collections.abc import Mapping
from pathlib import Path

from broker.accounts import AccountError, AccountSettings, load_accounts
from broker.conf import ACL_NAME, PASSWD_NAME
from broker.files import write_private
from broker.make_acl import acl_text
from broker.make_cert import CERT_NAME, DEFAULT_NAMES, KEY_NAME, make_self_signed
from broker.make_passwd import ITERATIONS, password_file_text

logger = logging.getLogger(__name__)

TLS_DIR = "tls"


def prepare(
    out: Path,
    settings: AccountSettings,
    env: Mapping[str, str],
    *,
    production: bool = True,
    cert_names: tuple[str, ...] = (),
    iterations: int = ITERATIONS,
    tls: bool = True,
) -> None:
    """Write ``passwd`` and ``acl`` into ``out``; with ``tls``, also ``tls/server.crt`` and ``.key`` unless there."""
    accounts = load_accounts(settings, env, production=production)
    write_private(out / PASSWD_NAME, password_file_text(accounts, iterations=iterations))
    write_private(out / ACL_NAME, acl_text((a.username, a.role) for a in accounts), mode=0o644)
    if tls:
        _certificate(out / TLS_DIR, cert_names)


def _certificate(tls: Path, cert_names: tuple[str, ...]) -> None:
    if (tls / CERT_NAME).exists() and (tls / KEY_NAME).exists():
        logger.info("keeping the TLS certificate in %s", tls)
    else:
        make_self_signed(tls, cert_names or DEFAULT_NAMES)
        logger.warning("made a self-signed TLS certificate in %s; replace it with your CA's", tls)


def _chown_tree(root: Path, owner: str) -> None:
    uid, _, gid = owner.partition(":")
    for path in [root, *root.rglob("*")]:
        os.chown(path, int(uid), int(gid or uid))


def main(argv: list[str] | None = None) -> int:
    """Command line for :func:`prepare`."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="secrets directory to fill")
    parser.add_argument("--mode", choices=("production", "development"), default="production")
    parser.add_argument("--cert-name", action="append", default=[], help="TLS host name or IP (repeatable)")
    parser.add_argument("--chown", metavar="UID:GID", help="hand the files to the broker's user afterwards")
    parser.add_argument("--no-tls", action="store_true", help="no certificate (a loopback-only listener needs none)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        prepare(
            args.out,
            AccountSettings(),
            os.environ,
            production=args.mode == "production",
            cert_names=tuple(args.cert_name),
            tls=not args.no_tls,
        )
    except (AccountError, ValueError) as exc:
        print(exc, file=sys.stderr)
        return 2
    if args.chown:
        _chown_tree(args.out, args.chown)
    return 0


if __name__ == "__main__":
    sys.exit(main())
