"""Debian's Chromium, headless, as the browser benchmarks and tests drive it through Playwright."""

from __future__ import annotations

import contextlib
import shutil
from collections.abc import Iterator
from typing import Any

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
    "--autoplay-policy=no-user-gesture-required",
]


def require_chromium() -> str:
    """The browser's path; exits with the package to install when it is missing."""
    if shutil.which(CHROMIUM) is None:
        raise SystemExit(f"{CHROMIUM} is missing (apt-get install chromium)")
    return CHROMIUM


@contextlib.contextmanager
def headless_chromium() -> Iterator[Any]:
    """Debian's Chromium launched headless through Playwright (a ``Browser``), closed on the way out."""
    from playwright.sync_api import sync_playwright

    path = require_chromium()
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=path, args=CHROMIUM_ARGS, headless=True)
        try:
            yield browser
        finally:
            browser.close()
