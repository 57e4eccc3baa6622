"""Write a Mosquitto 2 password file (PBKDF2-SHA512, ``$7$``) from ``INUS_BROKER_*`` environment variables.

Run ``python -m broker.make_passwd --out FILE``; ``--mode development`` accepts weak passwords.
"""

from __future__ import annotations

import argparse
import base64
import hashlib
import hmac
import logging
import os
import secrets
import sys
from collections.abc import Iterable
from pathlib import Path

from broker.accounts import Account, AccountError, AccountSettings, load_accounts
from broker.files import write_private

logger = logging.getLogger(__name__)

ITERATIONS = 1000
SALT_BYTES = 12
HASH_BYTES = 64
_PREFIX = "$7$"


def hash_password(password: str, *, salt: bytes | None = None, iterations: int = ITERATIONS) -> str:
    """Mosquitto's ``$7$<iterations>$<base64 salt>$<base64 PBKDF2-HMAC-SHA512>`` encoding of a password."""
    if iterations < 1:
        raise ValueError("iterations must be positive")
    salt = secrets.token_bytes(SALT_BYTES) if salt is None else salt
    digest = hashlib.pbkdf2_hmac("sha512", password.encode("utf-8"), salt, iterations, HASH_BYTES)
    return f"{_PREFIX}{iterations}${base64.b64encode(salt).decode()}${base64.b64encode(digest).decode()}"


def verify_password(encoded: str, password: str) -> bool:
    """Whether ``password`` matches a ``$7$`` hash (also those written by ``mosquitto_passwd``)."""
    parts = encoded.split("$")
    if len(parts) != 5 or parts[0] != "" or parts[1] != "7":
        raise ValueError("not a Mosquitto $7$ hash")
    iterations = int(parts[2])
    salt, expected = base64.b64decode(parts[3]), base64.b64decode(parts[4])
    digest = hashlib.pbkdf2_hmac("sha512", password.encode("utf-8"), salt, iterations, len(expected))
    return hmac.compare_digest(digest, expected)


def password_file_text(accounts: Iterable[Account], *, iterations: int = ITERATIONS) -> str:
    """One ``user:hash`` line per account, sorted by user name."""
    lines = [f"{a.username}:{hash_password(a.password, iterations=iterations)}" for a in accounts]
    return "\n".join(sorted(lines)) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Command line: write the password file, exit 2 with the reasons when accounts are refused."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="password file to write")
    parser.add_argument("--mode", choices=("production", "development"), default="production")
    parser.add_argument("--iterations", type=int, default=ITERATIONS, help="PBKDF2 iterations")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        accounts = load_accounts(AccountSettings(), os.environ, production=args.mode == "production")
    except (AccountError, ValueError) as exc:
        print(exc, file=sys.stderr)
        return 2
    write_private(args.out, password_file_text(accounts, iterations=args.iterations))
    logger.info("wrote %d users to %s", len(accounts), args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
