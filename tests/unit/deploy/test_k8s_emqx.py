"""deploy/k8s/emqx_auth.py: EMQX's users and first-match ACL rendered from the broker's accounts and rules."""

from __future__ import annotations

import csv
import io
import re
from pathlib import Path

import paho.mqtt.client as mqtt
import pytest

from broker.accounts import Role
from deploy.k8s.emqx_auth import ACL_NAME, USERS_NAME, acl_text, main, read_env_file
from shared.contracts import topics
from shared.contracts.topics import CommandKind, Filters

ROOT = Path(__file__).resolve().parents[3]
USERS = [
    ("detection", Role.SERVICE),
    ("ingest", Role.SERVICE),
    ("backend", Role.BACKEND),
    ("consumer", Role.READONLY),
    ("uav1", Role.ASSET),
]
_RULE = re.compile(r'^\{(allow|deny), \{username, "([^"]+)"\}, (publish|subscribe|all), \[(.*)\]\}\.$')


def evaluate(acl: str, username: str, action: str, topic_filter: str) -> bool:
    """EMQX's file source: the first rule whose user, action and topic match decides; ``{deny, all}`` ends it."""
    for line in acl.splitlines():
        if line == "{deny, all}.":
            return False
        match = _RULE.match(line)
        if match is None:
            continue
        permission, user, rule_action, quoted = match.groups()
        if user != username or rule_action not in (action, "all"):
            continue
        for rule_topic in re.findall(r'"([^"]+)"', quoted):
            if rule_topic == topic_filter or mqtt.topic_matches_sub(rule_topic, topic_filter):
                return permission == "allow"
    return False


@pytest.fixture(scope="module")
def acl() -> str:
    return acl_text(USERS)


def test_every_rule_line_parses_and_the_file_ends_denying_everything(acl: str) -> None:
    lines = [line for line in acl.splitlines() if line and not line.startswith("%%")]
    assert lines[-1] == "{deny, all}."
    assert all(_RULE.match(line) for line in lines[:-1])
    assert {m.group(2) for m in map(_RULE.match, lines[:-1]) if m} == {name for name, _ in USERS}


def test_services_work_the_pipeline_but_never_send_commands(acl: str) -> None:
    assert evaluate(acl, "detection", "subscribe", Filters.FRAMES)
    assert evaluate(acl, "detection", "publish", topics.detections("uav1", "rgb"))
    assert evaluate(acl, "detection", "publish", topics.service_availability("detection", "pod-1"))
    assert not evaluate(acl, "detection", "publish", topics.service_availability("ingest", "0"))
    assert not evaluate(acl, "detection", "publish", topics.command("uav1", "rgb", CommandKind.ZOOM))


def test_only_the_backend_sends_commands_and_assets_touch_only_their_own_topics(acl: str) -> None:
    assert evaluate(acl, "backend", "publish", topics.command("uav1", "rgb", CommandKind.TRACK_START))
    assert evaluate(acl, "backend", "subscribe", Filters.LOCALIZED)
    assert evaluate(acl, "uav1", "publish", topics.frames("uav1", "rgb"))
    assert not evaluate(acl, "uav1", "publish", topics.frames("cam2", "ir"))
    assert evaluate(acl, "uav1", "subscribe", topics.command("uav1", "rgb", CommandKind.POINT))
    assert not evaluate(acl, "uav1", "subscribe", topics.command("cam2", "ir", CommandKind.POINT))


def test_a_read_only_consumer_cannot_reach_raw_imagery_through_a_wildcard(acl: str) -> None:
    """EMQX authorizes the subscription filter, so the whole-tree filter must be refused, not filtered."""
    assert evaluate(acl, "consumer", "subscribe", Filters.DETECTIONS)
    assert evaluate(acl, "consumer", "subscribe", Filters.camera("uav1", "rgb", "localized"))
    assert not evaluate(acl, "consumer", "subscribe", Filters.ALL)
    assert not evaluate(acl, "consumer", "subscribe", Filters.FRAMES)
    assert not evaluate(acl, "consumer", "subscribe", Filters.LIDAR_SCANS)
    assert not evaluate(acl, "consumer", "publish", topics.detections("uav1", "rgb"))
    assert not evaluate(acl, "nobody", "subscribe", Filters.DETECTIONS)


def test_main_writes_both_files_from_the_env_example_once_passwords_are_set(tmp_path: Path) -> None:
    env_file = tmp_path / ".env"
    lines = []
    for number, line in enumerate((ROOT / ".env.example").read_text(encoding="utf-8").splitlines()):
        key, sep, value = line.partition("=")
        filled = f"Zq7-emqx-Secret-{number:03d}" if sep and "PASSWORD" in key and not value else value
        lines.append(f"{key}={filled}" if sep else line)
    env_file.write_text("\n".join(lines) + "\n", encoding="utf-8")
    assert main(["--env-file", str(env_file), "--out", str(tmp_path / "out")]) == 0
    rows = list(csv.DictReader(io.StringIO((tmp_path / "out" / USERS_NAME).read_text(encoding="utf-8"))))
    env = read_env_file(env_file)
    roles = ("SERVICE", "BACKEND", "READONLY", "BRIDGE")
    expected = {name for role in roles for name in env[f"INUS_BROKER_{role}_USERS"].split(",")}
    assert {"backend", "consumer", "events"} <= expected
    assert {row["user_id"] for row in rows} == expected
    assert all(row["password"] == env[f"INUS_BROKER_PASSWORD_{row['user_id'].upper()}"] for row in rows)
    assert (tmp_path / "out" / USERS_NAME).stat().st_mode & 0o077 == 0
    assert "{deny, all}." in (tmp_path / "out" / ACL_NAME).read_text(encoding="utf-8")


def test_main_refuses_weak_passwords(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    env_file = tmp_path / ".env"
    env_file.write_text("INUS_BROKER_SERVICE_USERS=detection\nINUS_BROKER_PASSWORD_DETECTION=short\n")
    assert main(["--env-file", str(env_file), "--out", str(tmp_path / "out")]) == 2
    assert "detection" in capsys.readouterr().err
    assert not (tmp_path / "out" / USERS_NAME).exists()
