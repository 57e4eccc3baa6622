"""The shipped stack as a user starts it (``python -m services.stack``, what ``make demo`` runs) and Chromium.

One stack serves the whole package (torn down before the rest of the suite runs); each test file gets its own
logged-in page. Only ports and the run folder differ from ``make demo``: the admin logs in with the password the
back end prints.
"""

from __future__ import annotations

import json
import os
import shutil
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from bench.support.browser import CHROMIUM, headless_chromium
from bench.support.stack import demo_stack
from tests.acceptance.shipped import Stack

FIRST = "test_video_stack.py"
"""Run first on the fresh stack: the officer's first look (the other files leave zones, layers and alerts)."""
READY_S = 60.0
"""Readiness: from the login click to the workstation's ready state (a loaded machine loads its lists slowly)."""


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The acceptance files in their order (FIRST, then the others by name), other tests where they were."""
    here = Path(__file__).parent
    places = [i for i, item in enumerate(items) if item.path.parent == here]
    ordered = sorted((items[i] for i in places), key=lambda item: item.path.name != FIRST)
    for i, item in zip(places, ordered, strict=True):
        items[i] = item


@pytest.fixture(scope="package")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Stack]:
    """``python -m services.stack`` on free ports; the admin's login read from the line the back end prints."""
    run_dir = tmp_path_factory.mktemp("stack")
    lines: list[str] = []
    try:
        with demo_stack(run_dir) as running:
            lines = running.lines
            s = Stack(running.url, running.process, running.lines, running.username, running.password)
            body = json.dumps({"username": s.username, "password": s.password}).encode()
            req = urllib.request.Request(
                s.url + "/api/v1/auth/login", data=body, headers={"Content-Type": "application/json"}
            )
            with urllib.request.urlopen(req, timeout=10) as res:
                s.token = json.loads(res.read())["token"]
            yield s
    finally:
        log = run_dir / "stack-output.log"
        log.write_text("\n".join(lines) + "\n", encoding="utf-8")
        print(f"\nstack output: {log}")


@pytest.fixture(scope="package")
def shots(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Where screenshots go: $INUS_ACCEPTANCE_SHOTS, else a folder of the pytest run (printed)."""
    given = os.environ.get("INUS_ACCEPTANCE_SHOTS")
    path = Path(given) if given else tmp_path_factory.mktemp("shots")
    path.mkdir(parents=True, exist_ok=True)
    print(f"\nscreenshots: {path}")
    return path


@pytest.fixture(scope="package")
def browser() -> Iterator[Any]:
    """Headless Debian Chromium through Playwright."""
    if shutil.which(CHROMIUM) is None:
        pytest.fail("Debian's chromium is missing: apt-get install chromium (make system-deps)")
    with headless_chromium() as b:
        yield b


@pytest.fixture(scope="module")
def page(stack: Stack, browser: Any) -> Iterator[Any]:
    """A fresh workstation page of this test file, logged in as the admin the back end printed (no page errors)."""
    context = browser.new_context(viewport={"width": 1600, "height": 900}, accept_downloads=True)
    p = context.new_page()
    errors: list[str] = []
    p.on("pageerror", lambda e: errors.append(str(e)))
    p.goto(stack.url + "/")
    p.fill("#login-user", stack.username)
    p.fill("#login-pass", stack.password)
    p.click("#login-submit")
    p.wait_for_selector("body.ready", timeout=READY_S * 1000)
    try:
        yield p
    finally:
        context.close()
        assert not errors, errors
