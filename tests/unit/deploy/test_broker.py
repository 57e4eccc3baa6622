"""broker/: accounts and password checks, the $7$ hash, the ACL derived from the topic tree, config rendering."""

from __future__ import annotations

import base64
import getpass
import shutil
import subprocess
from pathlib import Path

import paho.mqtt.client as mqtt
import pytest

from broker.accounts import (
    AccountError,
    AccountSettings,
    Role,
    load_accounts,
    password_variable,
    role_password_variable,
    weakness,
)
from broker.conf import DEVELOPMENT_CONF, PRODUCTION_CONF, listener_ports, render
from broker.conf import main as render_main
from broker.make_acl import RULES, Access, Rule, acl_text, level_filter, settings_users
from broker.make_passwd import hash_password, password_file_text, verify_password
from broker.prepare import prepare
from shared.contracts import topics
from shared.contracts.topics import CommandKind, TopicKind

STRONG = "Vq8-xR2_pL9zKw4T"
# Written by mosquitto_passwd 2.0.11 for user alice, password "secret".
MOSQUITTO_PASSWD_LINE = (
    "alice:$7$101$/qi8VwrzJFnKM53x$DoEXSTzCRF2vpLE84LxtamdEO5KA5bYbdKxjR8vRXDJQPsevbkQvnjidxPmu+3+ziwg+rPh7/"
    "HiS0fgItxQCXg=="
)


def _settings(
    asset_users: str = "",
    service_users: str = "",
    backend_users: str = "",
    readonly_users: str = "",
    bridge_users: str = "",
) -> AccountSettings:
    return AccountSettings.model_validate(
        {
            "asset_users": asset_users,
            "service_users": service_users,
            "backend_users": backend_users,
            "readonly_users": readonly_users,
            "bridge_users": bridge_users,
        }
    )


# --- accounts -------------------------------------------------------------------------------------


def test_user_lists_parse_from_comma_or_space_separated_strings() -> None:
    settings = _settings(asset_users="uav1, cam-2 usv_a", service_users="detection")
    assert settings.asset_users == ["uav1", "cam-2", "usv_a"]
    assert settings.by_role()[Role.SERVICE] == ["detection"]


def test_user_names_must_be_topic_levels_and_unique() -> None:
    with pytest.raises(ValueError, match="user name"):
        _settings(asset_users="uav/1")
    with pytest.raises(ValueError, match="clashes"):
        _settings(asset_users="cam-1", readonly_users="cam_1")


@pytest.mark.parametrize(
    ("password", "reason"),
    [
        ("", "empty"),
        ("short1", "shorter"),
        ("changeme", "shorter"),
        ("password1234", "default"),
        ("changeme0000", "default"),
        ("my-uav1-password", "user name"),
    ],
)
def test_weak_passwords_are_named(password: str, reason: str) -> None:
    found = weakness("uav1", password)
    assert found is not None and reason in found


def test_strong_password_passes() -> None:
    assert weakness("uav1", STRONG) is None


def test_missing_password_names_both_variables() -> None:
    with pytest.raises(AccountError) as err:
        load_accounts(_settings(service_users="detection"), {}, production=True)
    assert password_variable("detection") in str(err.value)
    assert role_password_variable(Role.SERVICE) in str(err.value)


def test_role_password_serves_services_but_not_assets_in_production() -> None:
    env = {role_password_variable(Role.SERVICE): STRONG, role_password_variable(Role.ASSET): STRONG + "a"}
    accounts = load_accounts(_settings(service_users="detection,tracking"), env, production=True)
    assert {a.username: a.password for a in accounts} == {"detection": STRONG, "tracking": STRONG}
    with pytest.raises(AccountError, match="its own password"):
        load_accounts(_settings(asset_users="uav1"), env, production=True)


def test_development_mode_accepts_weak_but_not_empty_passwords() -> None:
    accounts = load_accounts(
        _settings(backend_users="backend"), {password_variable("backend"): "dev"}, production=False
    )
    assert accounts[0].password == "dev"
    with pytest.raises(AccountError):
        load_accounts(_settings(backend_users="backend"), {}, production=False)


def test_production_refuses_weak_passwords() -> None:
    with pytest.raises(AccountError, match="shorter"):
        load_accounts(_settings(backend_users="backend"), {password_variable("backend"): "dev"}, production=True)


# --- password file ----------------------------------------------------------------------------------


def test_hash_has_mosquitto_7_format_and_verifies() -> None:
    encoded = hash_password(STRONG, iterations=1000)
    prefix, iterations, salt, digest = encoded.split("$")[1:]
    assert (prefix, iterations, len(salt), len(digest)) == ("7", "1000", 16, 88)
    assert verify_password(encoded, STRONG)
    assert not verify_password(encoded, STRONG + "x")
    assert hash_password(STRONG) != hash_password(STRONG), "each hash gets a fresh salt"


def test_hashes_written_by_mosquitto_passwd_verify() -> None:
    user, encoded = MOSQUITTO_PASSWD_LINE.split(":", 1)
    assert user == "alice"
    assert verify_password(encoded, "secret")
    assert not verify_password(encoded, "Secret")


def test_same_salt_gives_the_same_hash_as_mosquitto_passwd(tmp_path: Path) -> None:
    binary = shutil.which("mosquitto_passwd")
    if binary is None:
        pytest.skip("mosquitto_passwd not installed")
    subprocess.run([binary, "-c", "-b", str(tmp_path / "pw"), "bob", STRONG], check=True)
    encoded = (tmp_path / "pw").read_text().strip().split(":", 1)[1]
    _, _, iterations, salt, _ = encoded.split("$")
    assert hash_password(STRONG, salt=base64.b64decode(salt), iterations=int(iterations)) == encoded


def test_password_file_has_one_sorted_line_per_account() -> None:
    accounts = load_accounts(
        _settings(service_users="tracking,detection"),
        {role_password_variable(Role.SERVICE): STRONG},
        production=True,
    )
    lines = password_file_text(accounts).splitlines()
    assert [line.split(":")[0] for line in lines] == ["detection", "tracking"]
    assert all(verify_password(line.split(":", 1)[1], STRONG) for line in lines)


def test_prepare_writes_private_files_and_keeps_an_existing_certificate(tmp_path: Path) -> None:
    env = {password_variable("backend"): STRONG}
    prepare(tmp_path, _settings(backend_users="backend"), env)
    assert (tmp_path / "passwd").stat().st_mode & 0o077 == 0
    assert (tmp_path / "tls" / "server.key").stat().st_mode & 0o077 == 0
    cert = (tmp_path / "tls" / "server.crt").read_bytes()
    prepare(tmp_path, _settings(backend_users="backend"), env)
    assert (tmp_path / "tls" / "server.crt").read_bytes() == cert


def test_prepare_without_tls_writes_the_accounts_only(tmp_path: Path) -> None:
    prepare(
        tmp_path,
        _settings(readonly_users="consumer"),
        {password_variable("consumer"): "dev"},
        production=False,
        tls=False,
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["acl", "passwd"]
    assert "user consumer\ntopic read inus/v1/#" in (tmp_path / "acl").read_text()


# --- ACL ----------------------------------------------------------------------------------------------


def _example(kind: TopicKind, asset: str = "uav1") -> str:
    """One concrete topic of each kind (a KeyError here means make_acl.py must learn a new kind)."""
    return {
        TopicKind.SERVICE_AVAILABILITY: topics.service_availability("detection", "0"),
        TopicKind.SERVICE_STATUS: topics.service_status("detection", "0"),
        TopicKind.ASSET_STATUS: topics.asset_status(asset),
        TopicKind.TELEMETRY: topics.telemetry(asset),
        TopicKind.FRAMES: topics.frames(asset, "cam0"),
        TopicKind.DETECTIONS: topics.detections(asset, "cam0"),
        TopicKind.TRACKED: topics.tracked(asset, "cam0"),
        TopicKind.TRACKS: topics.tracks(asset, "cam0"),
        TopicKind.LOCALIZED: topics.localized(asset, "cam0"),
        TopicKind.COMMAND: topics.command(asset, "cam0", CommandKind.ZOOM),
        TopicKind.COMMAND_ACK: topics.command_ack(asset, "cam0"),
        TopicKind.LIDAR_SCANS: topics.lidar_scans(asset, "lidar0"),
        TopicKind.OBSTACLES: topics.obstacles("harbour"),
        TopicKind.OBJECT_EVENTS: topics.object_events(asset, "cam0"),
        TopicKind.ALERTS: topics.alerts("detection"),
        TopicKind.DEAD_LETTER: topics.dead_letter("detection"),
        TopicKind.RECORDINGS: topics.recordings(asset, "cam0"),
    }[kind]


def _allowed(rules: list[Rule], topic: str, want: Access) -> bool:
    """Mosquitto's acl_file decision: a matching deny wins; else any matching rule with the access."""
    matching = [r for r in rules if mqtt.topic_matches_sub(r.topic_filter, topic)]
    if any(r.access is Access.DENY for r in matching):
        return False
    return any(r.access in (want, Access.READWRITE) for r in matching)


def test_every_rule_is_a_valid_filter_of_the_tree() -> None:
    for role, rules_for in RULES.items():
        for rule in rules_for("detection" if role is not Role.ASSET else "uav1"):
            assert rule.topic_filter == topics.validate_filter(rule.topic_filter)
            assert rule.topic_filter.startswith(topics.PREFIX + "/"), (role, rule)


WRITES = {
    Role.ASSET: {
        TopicKind.ASSET_STATUS,
        TopicKind.TELEMETRY,
        TopicKind.FRAMES,
        TopicKind.LIDAR_SCANS,
        TopicKind.COMMAND_ACK,
    },
    Role.SERVICE: {
        TopicKind.ASSET_STATUS,
        TopicKind.TELEMETRY,
        TopicKind.FRAMES,
        TopicKind.LIDAR_SCANS,
        TopicKind.DETECTIONS,
        TopicKind.TRACKED,
        TopicKind.TRACKS,
        TopicKind.OBSTACLES,
        TopicKind.COMMAND_ACK,
        TopicKind.SERVICE_AVAILABILITY,
        TopicKind.SERVICE_STATUS,
        TopicKind.DEAD_LETTER,
    },
    Role.BACKEND: {
        TopicKind.COMMAND,
        TopicKind.SERVICE_AVAILABILITY,
        TopicKind.SERVICE_STATUS,
        TopicKind.DEAD_LETTER,
        TopicKind.OBJECT_EVENTS,
        TopicKind.ALERTS,
    },
    Role.READONLY: set(),
    Role.BRIDGE: {TopicKind.SERVICE_AVAILABILITY, TopicKind.SERVICE_STATUS, TopicKind.DEAD_LETTER},
}
READS = {
    Role.ASSET: {TopicKind.COMMAND},
    Role.SERVICE: {
        TopicKind.ASSET_STATUS,
        TopicKind.TELEMETRY,
        TopicKind.FRAMES,
        TopicKind.LIDAR_SCANS,
        TopicKind.DETECTIONS,
        TopicKind.TRACKED,
        TopicKind.TRACKS,
        TopicKind.LOCALIZED,
        TopicKind.COMMAND,
        TopicKind.SERVICE_AVAILABILITY,
        TopicKind.OBJECT_EVENTS,
        TopicKind.RECORDINGS,
    },
    Role.BACKEND: set(TopicKind),
    Role.READONLY: set(TopicKind) - {TopicKind.FRAMES, TopicKind.LIDAR_SCANS},
    Role.BRIDGE: {
        TopicKind.OBJECT_EVENTS,
        TopicKind.LOCALIZED,
        TopicKind.OBSTACLES,
        TopicKind.ASSET_STATUS,
        TopicKind.TELEMETRY,
        TopicKind.SERVICE_AVAILABILITY,
    },
}


@pytest.mark.parametrize("role", list(Role))
def test_acl_matrix_per_role(role: Role) -> None:
    user = {
        Role.ASSET: "uav1",
        Role.SERVICE: "detection",
        Role.BACKEND: "backend",
        Role.READONLY: "ro",
        Role.BRIDGE: "events",
    }[role]
    rules = RULES[role](user)
    for kind in TopicKind:
        topic = _example(kind, asset="uav1")
        own = (TopicKind.SERVICE_AVAILABILITY, TopicKind.SERVICE_STATUS, TopicKind.DEAD_LETTER, TopicKind.ALERTS)
        if kind in own and role in (Role.BACKEND, Role.BRIDGE):
            topic = topic.replace("detection", user)
        assert _allowed(rules, topic, Access.WRITE) == (kind in WRITES[role]), (role, kind, "write")
        assert _allowed(rules, topic, Access.READ) == (kind in READS[role]), (role, kind, "read")


def test_asset_rules_never_reach_another_asset() -> None:
    rules = RULES[Role.ASSET]("uav1")
    for kind in TopicKind:
        topic = _example(kind, asset="cam2")
        assert not _allowed(rules, topic, Access.WRITE) and not _allowed(rules, topic, Access.READ), kind


def test_services_speak_only_for_themselves() -> None:
    rules = RULES[Role.SERVICE]("tracking")
    assert _allowed(rules, topics.service_availability("tracking", "3"), Access.WRITE)
    assert not _allowed(rules, topics.service_availability("detection", "3"), Access.WRITE)
    assert _allowed(rules, topics.service_status("tracking", "3"), Access.WRITE)
    assert not _allowed(rules, topics.service_status("detection", "3"), Access.WRITE)
    assert not _allowed(rules, topics.dead_letter("detection"), Access.WRITE)
    for kind in CommandKind:
        assert not _allowed(rules, topics.command("uav1", "cam0", kind), Access.WRITE)


def test_only_the_localization_account_writes_localized_objects() -> None:
    topic = topics.localized("uav1", "rgb")
    for role, rules_for in RULES.items():
        for user in ("localization", "detection", "ingest", "tracking", "usv_fusion", "uav1", "backend", "events"):
            writes = _allowed(rules_for(user), topic, Access.WRITE)
            assert writes == (role is Role.SERVICE and user == "localization"), (role, user)
    assert _allowed(RULES[Role.SERVICE]("tracking"), topic, Access.READ)


def test_bridge_reads_what_it_forwards_and_speaks_only_for_itself() -> None:
    rules = RULES[Role.BRIDGE]("events")
    assert _allowed(rules, topics.service_availability("events", "0"), Access.WRITE)
    assert not _allowed(rules, topics.service_availability("backend", "0"), Access.WRITE)
    assert not _allowed(rules, topics.localized("uav1", "rgb"), Access.WRITE)
    assert not _allowed(rules, topics.frames("uav1", "rgb"), Access.READ)
    assert AccountSettings().bridge_users == ["events"]
    assert ("events", Role.BRIDGE) in settings_users(AccountSettings())


def test_acl_file_has_an_anonymous_uptime_line_then_a_block_per_user() -> None:
    text = acl_text([("uav1", Role.ASSET), ("backend", Role.BACKEND)])
    lines = [line for line in text.splitlines() if line and not line.startswith("#")]
    assert lines[0] == "topic read $SYS/broker/uptime"
    assert lines.index("user backend") < lines.index("user uav1")
    assert "topic read inus/v1/assets/uav1/cameras/+/commands/zoom" in lines
    assert "pattern" not in text.split()


def test_level_filter_refuses_a_builder_that_drops_an_argument() -> None:
    with pytest.raises(ValueError, match="exactly one level"):
        level_filter(lambda _a, _b: topics.telemetry("uav1"), "x", "y")


# --- config -----------------------------------------------------------------------------------------


def test_production_config_refuses_anonymous_on_public_listeners() -> None:
    text = PRODUCTION_CONF.read_text()
    blocks = text.split("\nlistener ")[1:]
    assert sorted(listener_ports(text)) == [1880, 1883, 8883]
    for block in blocks:
        port = int(block.split()[0])
        settings = dict(line.split(None, 1) for line in block.splitlines()[1:] if line and not line.startswith("#"))
        assert "password_file" in settings and "acl_file" in settings, port
        if port == 1880:
            assert block.split("\n")[0].split()[1] == "127.0.0.1"
        else:
            assert settings["allow_anonymous"] == "false", port
    assert "certfile /mosquitto/secrets/tls/server.crt" in text
    assert "persistence true" in text


def test_render_maps_ports_and_paths_and_refuses_unknown_keys() -> None:
    text = render(
        PRODUCTION_CONF.read_text(),
        ports={1883: 1, 8883: 2, 1880: 3},
        host="127.0.0.1",
        values={"acl_file": "/tmp/acl"},
    )
    assert listener_ports(text) == [1, 2, 3]
    assert "\nacl_file /mosquitto/secrets/acl" not in text and text.count("\nacl_file /tmp/acl") == 3
    with pytest.raises(ValueError, match="no port"):
        render(DEVELOPMENT_CONF.read_text(), ports={})
    with pytest.raises(ValueError, match="never sets"):
        render(DEVELOPMENT_CONF.read_text(), ports={1883: 1}, values={"acl_file": "/x"})


def _blocks(text: str) -> dict[int, dict[str, str]]:
    """Each listener's settings, by port."""
    return {
        int(block.split()[0]): dict(line.split(None, 1) for line in block.splitlines()[1:] if line[:1].isalpha())
        for block in text.split("\nlistener ")[1:]
    }


def test_the_development_config_keeps_anonymous_services_and_adds_a_consumers_listener(tmp_path: Path) -> None:
    plain = tmp_path / "plain.conf"
    assert render_main(["--port", "1883=11", "--host", "127.0.0.1", "--out", str(plain)]) == 0
    assert _blocks(plain.read_text()) == {11: {"protocol": "mqtt", "allow_anonymous": "true"}}
    conf = tmp_path / "dev.conf"
    argv = ["--port", "1883=11", "--port", "1884=12", "--host", "127.0.0.1", "--out", str(conf)]
    assert render_main([*argv, "--consumers", str(tmp_path / "accounts")]) == 0
    text = conf.read_text()
    assert "\nper_listener_settings true\n" in text and f"\nuser {getpass.getuser()}\n" in text
    assert listener_ports(text) == [11, 12]
    consumers = _blocks(text)[12]
    assert consumers["allow_anonymous"] == "false"
    assert consumers["password_file"] == str(tmp_path / "accounts" / "passwd")
    assert consumers["acl_file"] == str(tmp_path / "accounts" / "acl")
    assert "listener 11 127.0.0.1" in text and "listener 12 127.0.0.1" in text
    with pytest.raises(SystemExit):
        render_main(["--template", "production", *argv, "--consumers", str(tmp_path)])


def test_only_the_ingest_account_announces_recorded_segments() -> None:
    topic = topics.recordings("uav1", "rgb")
    for role, rules_for in RULES.items():
        for user in ("ingest", "detection", "localization", "uav1", "backend", "events"):
            writes = _allowed(rules_for(user), topic, Access.WRITE)
            assert writes == (role is Role.SERVICE and user == "ingest"), (role, user)
