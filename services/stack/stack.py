"""Wire the local stack: pick or start the broker and database, then start and supervise every child."""

from __future__ import annotations

import functools
import importlib.util
import logging
import os
import secrets
import shutil
import signal
import subprocess
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from services.stack import servers
from services.stack.config import RUN_DIR, ChildConfig, StackSettings
from services.stack.health import AvailabilityWatcher, HealthMonitor
from services.stack.logs import PrefixedPrinter
from services.stack.platform import SECRET_REF, account_variable, load_platform
from services.stack.supervisor import SERVER_TIER, Backoff, Child, ChildFailed, ChildSpec, Supervisor
from services.stack.udp_ports import UdpPorts, choose_udp_ports, move_asset_ports

logger = logging.getLogger(__name__)

REPO_ROOT = Path(__file__).resolve().parents[2]
PORT_ATTEMPTS = 3
ASSETS_FILE_VARIABLE = "INUS_INGEST_ASSETS_FILE"
"""Ingest's asset file, which the stack copies with moved UDP ports where the described ones are taken."""


def missing_main(module: str) -> str | None:
    """Why ``python -m module`` cannot run (None when it can), without running the module itself."""
    try:
        spec = importlib.util.find_spec(module)
        if spec is not None and spec.submodule_search_locations is not None:
            spec = importlib.util.find_spec(f"{module}.__main__")
    except (ImportError, ValueError) as exc:
        return f"{module} cannot be imported: {exc}"
    return None if spec is not None else f"{module} has no __main__ yet"


@dataclass(frozen=True, slots=True)
class Endpoints:
    """Where the children find the broker and the database."""

    mqtt_url: str
    mongo_uri: str


class Stack:
    """The broker, the database and the configured children, under one supervisor."""

    def __init__(self, settings: StackSettings, printer: PrefixedPrinter) -> None:
        self.settings = settings
        self._printer = printer
        self.supervisor = Supervisor(
            printer,
            backoff=Backoff(settings.backoff_initial_s, settings.backoff_max_s),
            stable_after_s=settings.stable_after_s,
            grace_s=settings.grace_s,
        )
        self.skipped: dict[str, str] = {}
        self.endpoints: Endpoints | None = None
        self._temp: Path | None = None
        self._watcher: AvailabilityWatcher | None = None
        self.health: HealthMonitor | None = None
        platform = load_platform()
        self.secrets = {name: secrets.token_urlsafe(24) for name in platform.generated_secrets()}
        """One value per run of each secret the description has the stack generate (WHEP token)."""
        self.consumers = {
            user: os.environ.get(account_variable(user)) or secrets.token_urlsafe(24)
            for user in platform.accounts.get("readonly", [])
        }
        """The read-only accounts' passwords on the embedded broker: the environment's, else one per run."""
        self._described_udp = {
            name: port.port for name, port in platform.services["ingest"].ports.items() if port.protocol == "UDP"
        }
        self.udp = UdpPorts(dict(self._described_udp), {})
        """This run's UDP port per described ingest port (chosen at start)."""

    def _run_dir(self) -> Path:
        if self.settings.run_dir is not None:
            self.settings.run_dir.mkdir(parents=True, exist_ok=True)
            return self.settings.run_dir
        self._temp = Path(tempfile.mkdtemp(prefix="inus-stack-"))
        return self._temp

    def _server(
        self,
        name: str,
        wanted: int,
        command: Callable[[int], list[str]],
        ready: Callable[[int], bool],
        quiet: str | None = None,
    ) -> int:
        """Start a server on ``wanted`` (or a free port), retrying on a port race; return its port."""
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        for attempt in range(PORT_ATTEMPTS):
            port = servers.pick_port(wanted if attempt == 0 else 0)
            if attempt == 0 and wanted and port != wanted:
                logger.warning("port %d is taken; %s uses %d", wanted, name, port)
            child = self.supervisor.start(ChildSpec(name, command(port), env, REPO_ROOT, tier=SERVER_TIER, quiet=quiet))
            try:
                self.supervisor.wait_ready(child, functools.partial(ready, port), self.settings.startup_timeout_s)
                return port
            except ChildFailed as exc:
                self._discard(child)
                if "in use" not in str(exc).lower() or attempt == PORT_ATTEMPTS - 1:
                    raise
                logger.warning("%s lost a race for port %d; trying another", name, port)
        raise ChildFailed(f"{name} found no free port in {PORT_ATTEMPTS} attempts")

    def _discard(self, child: Child) -> None:
        child.signal_group(signal.SIGKILL)
        if child.process is not None:
            child.process.wait()
        child.join_output()
        self.supervisor.forget(child)

    def _broker(self, run_dir: Path) -> str:
        if self.settings.mqtt_url:
            logger.info("using the broker at MQTT_URL (%s)", _redact(self.settings.mqtt_url))
            return self.settings.mqtt_url
        binary = servers.find_mosquitto(self.settings.mosquitto)
        if binary is None:
            raise servers.ServerUnavailable(f"{servers.MOSQUITTO_MISSING} ({self.settings.mosquitto} not found)")
        accounts = run_dir / "broker-accounts"
        if self.consumers:
            servers.consumer_accounts(accounts, self.consumers)
        consumer_ports: list[int] = []

        def command(port: int) -> list[str]:
            if not self.consumers:
                return servers.mosquitto_dev_command(binary, port, run_dir)
            wanted = self.settings.mqtt_consumer_port if not consumer_ports else 0
            consumer_ports.append(servers.pick_port(wanted, exclude=port))
            return servers.mosquitto_dev_command(binary, port, run_dir, (consumer_ports[-1], accounts))

        port = self._server(
            "broker", self.settings.mqtt_port, command, lambda p: servers.port_open(servers.LOOPBACK, p)
        )
        for user, password in self.consumers.items():
            given = os.environ.get(account_variable(user))
            shown = f"(password in {account_variable(user)})" if given else password
            url = f"mqtt://{servers.LOOPBACK}:{consumer_ports[-1]}"
            logger.info("MQTT consumer: %s  login: %s / %s", url, user, shown)
        return f"mqtt://{servers.LOOPBACK}:{port}"

    def _database(self, run_dir: Path) -> str:
        if self.settings.mongo_uri:
            logger.info("using the database at MONGO_URI (%s)", _redact(self.settings.mongo_uri))
            return self.settings.mongo_uri
        binary = servers.find_nx()
        port = self._server(
            "mongo",
            self.settings.mongo_port,
            lambda p: servers.nx_command(binary, p, run_dir / "mongo"),
            lambda p: servers.mongo_ping(f"mongodb://{servers.LOOPBACK}:{p}"),
            quiet=servers.NX_CHATTER,
        )
        return f"mongodb://{servers.LOOPBACK}:{port}"

    def _child_spec(self, config: ChildConfig, endpoints: Endpoints, run_dir: Path) -> ChildSpec | None:
        if config.command is not None:
            argv = [arg.replace(RUN_DIR, str(run_dir)) for arg in config.command]
        else:
            module = config.module or f"services.{config.name}"
            reason = missing_main(module)
            if reason is not None:
                self.skipped[config.name] = reason
                logger.warning("skipping %s: %s", config.name, reason)
                return None
            argv = [sys.executable, "-m", module]
        pythonpath = os.pathsep.join(p for p in (str(REPO_ROOT), os.environ.get("PYTHONPATH", "")) if p)
        env = {
            **os.environ,
            "MQTT_URL": endpoints.mqtt_url,
            "MONGO_URI": endpoints.mongo_uri,
            "PYTHONUNBUFFERED": "1",
            "PYTHONPATH": pythonpath,
            **{key: self._expand(value, run_dir) for key, value in config.env.items()},
        }
        if ASSETS_FILE_VARIABLE in config.env:
            described = Path(env[ASSETS_FILE_VARIABLE])
            env[ASSETS_FILE_VARIABLE] = str(move_asset_ports(REPO_ROOT / described, self.udp.moved, run_dir))
        availability = config.availability or (config.name if config.command is None else None)
        return ChildSpec(config.name, argv, env, REPO_ROOT, restart=config.restart, availability=availability)

    def _expand(self, value: str, run_dir: Path) -> str:
        """A child's environment value with the run folder, this run's secrets and UDP ports filled in."""
        value = self.udp.expand(value.replace(RUN_DIR, str(run_dir)))
        return SECRET_REF.sub(lambda m: self.secrets[m.group(1)], value)

    def _run_to_completion(self, spec: ChildSpec, timeout_s: float = 300.0) -> None:
        """Run a one-shot child (output prefixed like the others); raise when it fails."""
        logger.info("running %s to completion", spec.name)
        done = subprocess.run(
            spec.argv, env=spec.env, cwd=spec.cwd, capture_output=True, text=True, timeout=timeout_s, check=False
        )
        for line in (done.stdout + done.stderr).splitlines():
            self._printer.emit(spec.name, line)
        if done.returncode != 0:
            raise RuntimeError(f"{spec.name} failed with exit code {done.returncode}")

    def start(self) -> Endpoints:
        """Start the broker and database (unless given), the health watcher, then every enabled child."""
        run_dir = self._run_dir()
        self.udp = choose_udp_ports(self._described_udp, always_free=self.settings.free_udp_ports)
        try:
            endpoints = Endpoints(self._broker(run_dir), self._database(run_dir))
            self.endpoints = endpoints
            self._watcher = AvailabilityWatcher.from_url(endpoints.mqtt_url)
            self._watcher.start()
            self.health = HealthMonitor(
                self.supervisor,
                self._watcher,
                interval_s=self.settings.health_interval_s,
                grace_s=self.settings.availability_grace_s,
            )
            for config in self.settings.children:
                if not config.enabled:
                    continue
                spec = self._child_spec(config, endpoints, run_dir)
                if spec is None:
                    continue
                if config.oneshot:
                    self._run_to_completion(spec)
                else:
                    self.supervisor.start(spec)
        except BaseException:
            self.stop()
            raise
        logger.info(
            "stack up: MQTT_URL=%s MONGO_URI=%s; Ctrl-C stops it",
            _redact(endpoints.mqtt_url),
            _redact(endpoints.mongo_uri),
        )
        return endpoints

    def run(self) -> None:
        """Supervise until a stop is requested."""
        self.supervisor.run(self.health.tick if self.health is not None else None)

    def stop(self) -> None:
        """Stop every child, services first, then the database and broker; remove the temp directory."""
        self.supervisor.shutdown()
        if self._watcher is not None:
            self._watcher.stop()
            self._watcher = None
        if self._temp is not None:
            shutil.rmtree(self._temp, ignore_errors=True)
            self._temp = None
        logger.info("stack stopped")


def _redact(url: str) -> str:
    """Hide the password in a URL."""
    head, sep, tail = url.partition("@")
    if not sep or "://" not in head:
        return url
    scheme, _, creds = head.partition("://")
    user = creds.split(":", 1)[0]
    return f"{scheme}://{user}:***@{tail}"
