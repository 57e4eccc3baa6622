"""Make a self-signed TLS certificate and key (PEM) for the broker's TLS listener.

Run ``python -m broker.make_cert --out-dir DIR --name mqtt.example.org``. For production, prefer a
certificate from your own CA; this one lets clients pin the broker's certificate as their CA file.
"""

from __future__ import annotations

import argparse
import datetime as dt
import ipaddress
import logging
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import NameOID

from broker.files import write_private

logger = logging.getLogger(__name__)

CERT_NAME = "server.crt"
KEY_NAME = "server.key"
DEFAULT_NAMES = ("localhost", "127.0.0.1", "mosquitto")


@dataclass(frozen=True, slots=True)
class CertFiles:
    """Where a certificate and its key were written."""

    cert: Path
    key: Path


def _alt_name(name: str) -> x509.GeneralName:
    try:
        return x509.IPAddress(ipaddress.ip_address(name))
    except ValueError:
        return x509.DNSName(name)


def make_self_signed(out_dir: Path, names: Sequence[str] = DEFAULT_NAMES, days: int = 825) -> CertFiles:
    """Write ``server.crt`` (self-signed, EC P-256, subject alt names ``names``) and ``server.key``."""
    if not names:
        raise ValueError("at least one host name or address is needed")
    key = ec.generate_private_key(ec.SECP256R1())
    subject = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, names[0])])
    now = dt.datetime.now(dt.UTC)
    cert = (
        x509.CertificateBuilder()
        .subject_name(subject)
        .issuer_name(subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - dt.timedelta(minutes=5))
        .not_valid_after(now + dt.timedelta(days=days))
        .add_extension(x509.SubjectAlternativeName([_alt_name(n) for n in names]), critical=False)
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .sign(key, hashes.SHA256())
    )
    files = CertFiles(out_dir / CERT_NAME, out_dir / KEY_NAME)
    key_pem = key.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()
    )
    write_private(files.key, key_pem.decode())
    write_private(files.cert, cert.public_bytes(serialization.Encoding.PEM).decode(), mode=0o644)
    return files


def main(argv: list[str] | None = None) -> int:
    """Command line: write server.crt and server.key into --out-dir."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-dir", type=Path, required=True)
    parser.add_argument("--name", action="append", help="host name or IP the clients use (repeatable)")
    parser.add_argument("--days", type=int, default=825)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    files = make_self_signed(args.out_dir, args.name or DEFAULT_NAMES, args.days)
    logger.info("wrote %s and %s", files.cert, files.key)
    return 0


if __name__ == "__main__":
    sys.exit(main())
