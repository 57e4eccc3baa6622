"""Debian's Chromium, headless, as the browser benchmarks and tests drive it through Playwright."""

from __future__ import annotations

import shutil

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
