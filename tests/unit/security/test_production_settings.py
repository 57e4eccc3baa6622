"""Production mode refuses empty, default and weak secrets, reads secrets from ``*_FILE``, and never echoes one."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import ValidationError

from services.backend.config import BackendSettings
from services.ingest.config import IngestSettings
from services.stack.__main__ import production_problems
from services.stack.config import StackSettings
from shared.bus import BusSettings
from shared.settings import current_mode, uri_credentials_problem, weakness
from tests.unit.security.platform_env import STRONG


def secret_file(tmp_path: Path, name: str, value: str) -> str:
    path = tmp_path / name
    path.write_text(value + "\n", encoding="utf-8")  # as `echo` writes it
    return str(path)


def test_development_mode_is_the_default_and_checks_nothing(clean_env: pytest.MonkeyPatch) -> None:
    assert current_mode() == "development"
    bus = BusSettings()
    assert bus.mode == "development" and bus.credentials() == (None, None)
    assert BusSettings(password="weak").credentials() == (None, "weak")
    assert not BackendSettings().production and IngestSettings().whep_token is None
    clean_env.setenv("INUS_MQTT_USERNAME", "detection")
    clean_env.setenv("INUS_MQTT_PASSWORD", "dev")
    assert BusSettings().credentials() == ("detection", "dev")


def test_production_refuses_an_anonymous_or_passwordless_broker_login(clean_env: pytest.MonkeyPatch) -> None:
    clean_env.setenv("INUS_MODE", "production")
    with pytest.raises(ValidationError) as refused:
        BusSettings()
    message = str(refused.value)
    assert "INUS_MODE=production" in message
    assert "INUS_MQTT_USERNAME" in message and "INUS_MQTT_PASSWORD" in message and "INUS_MQTT_PASSWORD_FILE" in message


@pytest.mark.parametrize(
    ("password", "reason"),
    [
        ("short-1", "shorter than 12"),
        ("password1234", "well-known default"),
        ("changeme", "shorter than 12"),
        ("detection-is-my-password", "contains the user name"),
    ],
)
def test_production_refuses_weak_passwords_without_echoing_them(
    clean_env: pytest.MonkeyPatch, password: str, reason: str
) -> None:
    clean_env.setenv("INUS_MODE", "production")
    clean_env.setenv("INUS_MQTT_USERNAME", "detection")
    clean_env.setenv("INUS_MQTT_PASSWORD", password)
    with pytest.raises(ValidationError) as refused:
        BusSettings()
    assert reason in str(refused.value) and "INUS_MQTT_PASSWORD" in str(refused.value)
    assert password not in str(refused.value)


def test_production_refuses_a_weak_password_in_the_url_naming_it(clean_env: pytest.MonkeyPatch) -> None:
    clean_env.setenv("INUS_MODE", "production")
    clean_env.setenv("MQTT_URL", "mqtt://detection:mqtt@broker:1883")
    with pytest.raises(ValidationError, match="the password in MQTT_URL") as refused:
        BusSettings()
    assert ":mqtt@" not in str(refused.value)


def test_production_accepts_strong_secrets_from_the_environment(clean_env: pytest.MonkeyPatch) -> None:
    clean_env.setenv("INUS_MODE", "production")
    clean_env.setenv("INUS_MQTT_USERNAME", "detection")
    clean_env.setenv("INUS_MQTT_PASSWORD", STRONG)
    bus = BusSettings()
    assert bus.production and bus.credentials() == ("detection", STRONG)


def test_production_accepts_strong_secrets_from_files(clean_env: pytest.MonkeyPatch, tmp_path: Path) -> None:
    clean_env.setenv("INUS_MODE", "production")
    clean_env.setenv("INUS_MQTT_USERNAME", "detection")
    clean_env.setenv("INUS_MQTT_PASSWORD_FILE", secret_file(tmp_path, "mqtt", STRONG))
    assert BusSettings().credentials() == ("detection", STRONG)
    clean_env.delenv("INUS_MQTT_PASSWORD_FILE")
    clean_env.delenv("INUS_MQTT_USERNAME")
    clean_env.setenv("MQTT_URL_FILE", secret_file(tmp_path, "url", f"mqtts://tracking:{STRONG}@broker:8883"))
    bus = BusSettings()
    assert bus.credentials() == ("tracking", STRONG) and bus.tls and bus.port == 8883


def test_a_secret_file_that_cannot_be_used_is_named(clean_env: pytest.MonkeyPatch, tmp_path: Path) -> None:
    clean_env.setenv("INUS_MQTT_PASSWORD_FILE", str(tmp_path / "missing"))
    with pytest.raises(ValidationError, match=r"INUS_MQTT_PASSWORD_FILE=.*cannot be read"):
        BusSettings()  # in development too: a file named but not there is a mistake
    clean_env.setenv("INUS_MQTT_PASSWORD_FILE", secret_file(tmp_path, "mqtt", STRONG))
    clean_env.setenv("INUS_MQTT_PASSWORD", STRONG)
    with pytest.raises(ValidationError, match="set INUS_MQTT_PASSWORD or INUS_MQTT_PASSWORD_FILE, not both"):
        BusSettings()


def test_production_refuses_a_ca_file_that_is_not_there(clean_env: pytest.MonkeyPatch, tmp_path: Path) -> None:
    clean_env.setenv("INUS_MODE", "production")
    clean_env.setenv("MQTT_URL", "mqtts://broker:8883")
    clean_env.setenv("INUS_MQTT_USERNAME", "detection")
    clean_env.setenv("INUS_MQTT_PASSWORD", STRONG)
    clean_env.setenv("INUS_MQTT_CA_FILE", str(tmp_path / "ca.crt"))
    with pytest.raises(ValidationError, match="INUS_MQTT_CA_FILE"):
        BusSettings()
    (tmp_path / "ca.crt").write_text("-----BEGIN CERTIFICATE-----\n", encoding="utf-8")
    assert BusSettings().ca_file == str(tmp_path / "ca.crt")


def test_the_back_end_follows_inus_mode_and_refuses_a_database_without_credentials(
    clean_env: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    clean_env.setenv("INUS_MODE", "production")
    clean_env.setenv("INUS_BACKEND_ADMIN_PASSWORD", STRONG)
    with pytest.raises(ValidationError, match=r"MONGO_URI .*no user name and password"):
        BackendSettings()
    clean_env.setenv("MONGO_URI", "mongodb://inus:mongo12345678@db:27017/?authSource=admin")
    with pytest.raises(ValidationError, match=r"MONGO_URI .*well-known default") as refused:
        BackendSettings()
    assert "mongo12345678" not in str(refused.value)
    clean_env.delenv("MONGO_URI")
    clean_env.delenv("INUS_BACKEND_ADMIN_PASSWORD")
    clean_env.setenv("MONGO_URI_FILE", secret_file(tmp_path, "uri", f"mongodb://inus:{STRONG}@db:27017/"))
    clean_env.setenv("INUS_BACKEND_ADMIN_PASSWORD_FILE", secret_file(tmp_path, "admin", STRONG))
    settings = BackendSettings()
    assert settings.production and settings.mongo_uri.endswith("@db:27017/")
    assert settings.admin_password is not None and settings.admin_password.get_secret_value() == STRONG
    clean_env.setenv("INUS_BACKEND_MODE", "development")  # the back end's own variable wins
    assert not BackendSettings().production


def test_ingest_refuses_a_weak_whep_token_in_production(clean_env: pytest.MonkeyPatch, tmp_path: Path) -> None:
    clean_env.setenv("INUS_MODE", "production")
    assert IngestSettings().whep_token is None  # unset: WHEP stays open, as the web UI needs today
    clean_env.setenv("INUS_INGEST_WHEP_TOKEN", "token")
    with pytest.raises(ValidationError, match="INUS_INGEST_WHEP_TOKEN"):
        IngestSettings()
    clean_env.delenv("INUS_INGEST_WHEP_TOKEN")
    clean_env.setenv("INUS_INGEST_WHEP_TOKEN_FILE", secret_file(tmp_path, "whep", STRONG))
    token = IngestSettings().whep_token
    assert token is not None and token.get_secret_value() == STRONG


def test_the_back_end_refuses_a_weak_whep_upstream_token_in_production(
    clean_env: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    clean_env.setenv("INUS_MODE", "production")
    clean_env.setenv("INUS_BACKEND_ADMIN_PASSWORD", STRONG)
    clean_env.setenv("MONGO_URI", f"mongodb://inus:{STRONG}@db:27017/")
    assert BackendSettings().whep_upstream_token is None  # unset: ingest's WHEP is open to the back end
    clean_env.setenv("INUS_BACKEND_WHEP_UPSTREAM_TOKEN", "token")
    with pytest.raises(ValidationError, match="INUS_BACKEND_WHEP_UPSTREAM_TOKEN") as refused:
        BackendSettings()
    assert "'token'" not in str(refused.value)
    clean_env.delenv("INUS_BACKEND_WHEP_UPSTREAM_TOKEN")
    clean_env.setenv("INUS_BACKEND_WHEP_UPSTREAM_TOKEN_FILE", secret_file(tmp_path, "whep", STRONG))
    token = BackendSettings().whep_upstream_token
    assert token is not None and token.get_secret_value() == STRONG


def test_the_stack_refuses_its_embedded_servers_and_weak_credentials(clean_env: pytest.MonkeyPatch) -> None:
    problems = production_problems(StackSettings())
    assert len(problems) == 2 and problems[0].startswith("MQTT_URL") and problems[1].startswith("MONGO_URI")
    weak = production_problems(StackSettings(mqtt_url="mqtt://broker:1883", mongo_uri="mongodb://db/"))
    assert any("INUS_MQTT_USERNAME" in p for p in weak) and any(p.startswith("MONGO_URI") for p in weak)
    strong = StackSettings(
        mqtt_url=f"mqtt://backend:{STRONG}@broker:1883", mongo_uri=f"mongodb://inus:{STRONG}@db:27017/"
    )
    assert production_problems(strong) == []


def test_secret_strength_rules() -> None:
    assert weakness("") == "it is empty"
    assert weakness("Root12345678") == "it is a well-known default" and weakness("root-shelf-7421") is None
    assert weakness(STRONG, username="backend") is None
    assert uri_credentials_problem("mongodb://db/?authMechanism=MONGODB-X509&tls=true") is None
    assert uri_credentials_problem(f"mongodb+srv://inus:{STRONG}@cluster.example.org/") is None
    assert uri_credentials_problem(f"mongodb://inus:{STRONG}@a:1,b:2/?replicaSet=rs0") is None
    assert "no user name" in str(uri_credentials_problem("mongodb://a:1,b:2/"))
    assert "contains the user name" in str(uri_credentials_problem("mongodb://inus:inus-password-9@db/"))
