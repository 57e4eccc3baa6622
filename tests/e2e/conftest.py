"""Fixtures of the browser tests: the platform on the real broker and database, and Debian's Chromium."""

from __future__ import annotations

import shutil
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from bench.support.browser import CHROMIUM, headless_chromium
from bench.support.renders import RENDER_OBSERVER
from shared.contracts import topics
from shared.contracts.base import Message
from tests.e2e import messages as m
from tests.e2e.harness import WEBUI_DIST, Platform, artifacts_dir, start_platform
from tests.fixtures.mosquitto import DevBroker

ASSET, CAMERA = "uav1", "eo"
OFFLINE_ASSET = "cam2"


class TelemetryBeat:
    """Publishes an asset's telemetry every ``period_s``, as a live asset does (the workstation marks an asset whose
    telemetry is older than 10 s as stale)."""

    def __init__(self, publish: Callable[[Message], object], asset: str, period_s: float = 2.0) -> None:
        self._publish = publish
        self.asset = asset
        self.period_s = period_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"telemetry-{asset}", daemon=True)

    def start(self) -> TelemetryBeat:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(2)

    def _run(self) -> None:
        while not self._stop.is_set():
            self._publish(m.telemetry(self.asset))
            self._stop.wait(self.period_s)


@pytest.fixture(scope="session")
def artifacts() -> Path:
    """The screenshot folder (printed so a person can look)."""
    path = artifacts_dir()
    print(f"\nscreenshots: {path}")
    return path


@pytest.fixture(scope="module")
def platform(mqtt_dev_broker: DevBroker, mongo_uri: str) -> Iterator[Platform]:
    """Back end (HTTP), anonymous broker, nx-27017, and the ingest's WHEP server with a synthetic camera."""
    if not (WEBUI_DIST / "index.html").is_file():
        pytest.fail("webui/dist is not built: run `make webui` (cd webui && npm ci && npm run build)")
    p = start_platform(mqtt_dev_broker.host, mqtt_dev_broker.port, mongo_uri, video=(ASSET, CAMERA))
    try:
        assert p.whep is not None
        p.publish(m.status(ASSET, CAMERA, p.whep.url_for(ASSET, CAMERA)), retain=True)
        beat = TelemetryBeat(p.publish, ASSET).start()
        yield p
    finally:
        beat.stop()
        for asset in (ASSET, OFFLINE_ASSET):
            p.publisher.publish(topics.asset_status(asset), b"", retain=True)  # leave no retained status behind
        p.stop()


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    """Headless Debian Chromium through Playwright."""
    if shutil.which(CHROMIUM) is None:
        pytest.fail("Debian's chromium is missing: apt-get install chromium (make system-deps)")
    with headless_chromium() as b:
        yield b


class Session:
    """A logged-in page and the console errors it produced."""

    def __init__(self, browser: Any, platform: Platform, role: str) -> None:
        self.context = browser.new_context(viewport={"width": 1600, "height": 900})
        self.context.add_init_script(RENDER_OBSERVER)
        self.page = self.context.new_page()
        self.errors: list[str] = []
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(f"page error: {e}"))
        self.page.goto(platform.url + "/")
        login(self.page, role)

    def close(self) -> None:
        self.context.close()


def login(page: Any, role: str) -> None:
    from tests.e2e.harness import PASSWORDS

    page.fill("#login-user", role)
    page.fill("#login-pass", PASSWORDS[role])
    page.click("#login-submit")
    page.wait_for_selector("body.ready", timeout=10_000)


@pytest.fixture(scope="module")
def officer(browser: Any, platform: Platform) -> Iterator[Session]:
    """The officer's page, shared by the tests of a module in order."""
    s = Session(browser, platform, "officer")
    try:
        yield s
    finally:
        s.close()


@pytest.fixture
def page(officer: Session) -> Any:
    """The officer's page."""
    return officer.page
