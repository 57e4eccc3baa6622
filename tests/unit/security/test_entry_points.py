"""Every entry point, started in production mode with the development defaults, exits non-zero naming the variable.

The entry points' ``main`` run in this process (the services' imports are paid once); one runs as a real
process too, for its exit status.
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.unit.security.platform_env import PLATFORM_PREFIXES, STRONG

ROOT = Path(__file__).resolve().parents[3]
BUS_VARIABLES = ("INUS_MQTT_USERNAME", "INUS_MQTT_PASSWORD")


@dataclass(frozen=True)
class Case:
    module: str
    argv: tuple[str, ...] | None
    names: tuple[str, ...]
    env: tuple[tuple[str, str], ...] = ()


CASES = {
    "ingest": Case("services.ingest.__main__", None, BUS_VARIABLES),
    "detection": Case("services.detection.__main__", None, BUS_VARIABLES),
    "tracking": Case("services.tracking.__main__", None, BUS_VARIABLES),
    "localization": Case("services.localization.__main__", None, BUS_VARIABLES),
    "usv_fusion": Case("services.usv_fusion.__main__", None, BUS_VARIABLES),
    "events": Case("services.events.__main__", None, BUS_VARIABLES),
    "sim-world": Case("services.sim.__main__", ("world", "--asset", "uav1"), BUS_VARIABLES),
    "sim-harbour": Case("services.sim.__main__", ("harbour",), BUS_VARIABLES),
    "backend": Case("services.backend.__main__", (), ("INUS_BACKEND_ADMIN_PASSWORD",)),
    "backend-database": Case(
        "services.backend.__main__", (), ("MONGO_URI",), (("INUS_BACKEND_ADMIN_PASSWORD", STRONG),)
    ),
    "stack": Case("services.stack.__main__", (), ("MQTT_URL", "MONGO_URI")),
}


def run_main(main: Callable[..., int], argv: tuple[str, ...] | None) -> int:
    try:
        return main() if argv is None else main(list(argv))
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else 1


@pytest.mark.timeout(60)
@pytest.mark.parametrize("name", sorted(CASES))
def test_production_mode_with_development_defaults_refuses_to_start(
    clean_env: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    case = CASES[name]
    clean_env.setenv("INUS_MODE", "production")
    for key, value in case.env:
        clean_env.setenv(key, value)
    main = importlib.import_module(case.module).main
    status = run_main(main, case.argv)
    said = capsys.readouterr().err
    assert status != 0, said[-2000:]
    assert "production" in said, said[-2000:]
    for variable in case.names:
        assert variable in said, f"{name} does not name {variable}:\n{said[-2000:]}"
    assert STRONG not in said


def test_a_service_process_exits_1_with_the_message() -> None:
    env = {k: v for k, v in os.environ.items() if not k.startswith(PLATFORM_PREFIXES)}
    env.update(INUS_MODE="production", PYTHONPATH=str(ROOT))
    done = subprocess.run(
        [sys.executable, "-m", "services.tracking"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert done.returncode == 1
    assert "tracking config error" in done.stderr and "INUS_MQTT_PASSWORD_FILE" in done.stderr
