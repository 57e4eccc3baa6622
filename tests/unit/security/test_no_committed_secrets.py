"""No secret is committed: no private key, no broker password hash, no ``.env``, no literal password value.

Test fixtures (``tests/``) may hold made-up ones; a stand-in (empty, ``${VAR}``, ``$(VAR)``, ``<...>``) is fine.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
ALLOWED_PREFIXES = ("tests/",)
SECRET_NAMES = re.compile(r"(^|/)(\.env|id_rsa|id_ed25519|[^/]*\.(pem|key|p12|pfx|jks)|passwd|passwordfile)$")
PRIVATE_KEY = re.compile(r"-----BEGIN [A-Z ]*PRIVATE KEY-----")
MOSQUITTO_HASH = re.compile(r"^[A-Za-z0-9_.@-]+:\$[67]\$\d+\$[A-Za-z0-9+/=]{8,}\$[A-Za-z0-9+/=]{16,}", re.MULTILINE)
SECRET_VARIABLE = r"[A-Za-z0-9_]*(?:PASSWORD|PASSWD|TOKEN|SECRET|COOKIE)[A-Za-z0-9_]*"
ASSIGNMENT = re.compile(
    rf"^[ \t]*(?:export[ \t]+|-[ \t]+)?[\"']?({SECRET_VARIABLE})[\"']?[ \t]*[:=][ \t]*(.*?)[ \t]*$", re.MULTILINE
)
K8S_VALUE = re.compile(rf"name:[ \t]*({SECRET_VARIABLE})[ \t]*\n[ \t]*value:[ \t]*(.*?)[ \t]*$", re.MULTILINE)
URI_PASSWORD = re.compile(r"\b(?:mongodb(?:\+srv)?|mqtts?)://[^:/\s@'\"]+:([^@\s'\"]+)@")
CONFIG_SUFFIXES = (".yaml", ".yml", ".env", ".example", ".conf", ".toml", ".ini", ".cfg", ".json", ".md")


def tracked_files() -> list[str]:
    git = shutil.which("git")
    if git is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout: the tracked files are unknown")
    listed = subprocess.run([git, "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    return [name for name in listed.decode().split("\0") if name and not name.startswith(ALLOWED_PREFIXES)]


def stand_in(value: str) -> bool:
    """Whether a committed value is no secret: empty, a reference to a variable, or a marked stand-in."""
    value = value.strip().strip("\"'").strip()
    return (
        not value
        or value.startswith(("${", "$(", "<", "valueFrom", "{"))
        or value in ("***", "...", "|", ">")
        or value.startswith("#")
    )


def problems_in(name: str, text: str) -> list[str]:
    """Why one tracked file holds a secret (empty when it holds none)."""
    found = [f"{name}: a private key" for _ in PRIVATE_KEY.finditer(text)]
    found += [f"{name}: a Mosquitto password hash" for _ in MOSQUITTO_HASH.finditer(text)]
    found += [f"{name}: a password in a URI" for m in URI_PASSWORD.finditer(text) if not _uri_stand_in(m[1])]
    if name.endswith(CONFIG_SUFFIXES) or Path(name).name.startswith(".env"):
        for pattern in (ASSIGNMENT, K8S_VALUE):
            found += [
                f"{name}: {m[1]} has a literal value"
                for m in pattern.finditer(text)
                if not m[1].endswith("_FILE") and not stand_in(m[2])  # a _FILE names a path, not a secret
            ]
    return found


def _uri_stand_in(password: str) -> bool:
    return password.startswith(("${", "$(", "{", "<", "*")) or password in ("password", "PASSWORD", "pw", "PW")


def test_the_scanner_finds_each_kind_of_secret() -> None:
    key = "-----BEGIN EC " + "PRIVATE KEY-----\nMHcCAQEE\n"
    assert problems_in("deploy/tls.txt", key)
    assert problems_in("broker/users.txt", "backend:$7$101$" + "A" * 16 + "$" + "B" * 64 + "\n")
    assert problems_in("deploy/app.yaml", "  INUS_MQTT_PASSWORD: hunter2-but-longer\n")
    assert problems_in("deploy/app.yaml", "- name: INUS_BACKEND_ADMIN_PASSWORD\n  value: s3cret-literal\n")
    assert problems_in("docs/x.md", "MONGO_URI=mongodb://inus:Real-Pass-9@db/\n")
    assert problems_in(".env", "INUS_BROKER_PASSWORD_BACKEND=abc\n")
    clean = 'INUS_MQTT_PASSWORD: ${INUS_BROKER_PASSWORD_INGEST:?set it}\nINUS_MONGO_PASSWORD=\nX_TOKEN: ""\n'
    assert problems_in("docker-compose.yml", clean) == []
    assert problems_in("deploy/k8s/backend.yaml", "value: mongodb://$(U):$(INUS_MONGO_PASSWORD)@$(H)/\n") == []
    assert problems_in("docs/x.md", "      INUS_MQTT_PASSWORD_FILE: /run/secrets/mqtt\n") == []


def test_no_secret_is_committed() -> None:
    names = tracked_files()
    found = [f"{name}: a file of a kind that holds secrets" for name in names if SECRET_NAMES.search(name)]
    for name in names:
        path = ROOT / name
        if not path.is_file() or path.stat().st_size > 2_000_000:
            continue
        data = path.read_bytes()
        if b"\0" in data[:4096]:
            continue  # binary (models, images)
        found += problems_in(name, data.decode("utf-8", errors="replace"))
    assert found == [], "\n".join(found)
