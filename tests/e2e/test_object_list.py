"""The event list as a list of objects in headless Chromium: one row per track, updated in place with the
back end's lifecycle (new, update, end), ended objects hidden unless the officer asks for them."""

from __future__ import annotations

from typing import Any

import pytest

from tests.e2e import messages as m
from tests.e2e.conftest import ASSET, CAMERA
from tests.e2e.harness import Platform

pytestmark = pytest.mark.browser

END_S = 10.0
"""The back end's ``event_end_after_s`` (its default)."""


def test_one_row_per_object_updated_in_place_then_ended(platform: Platform, page: Any) -> None:
    ident = "uav1.rgb.e2e0000001-m7"
    row = f"#event-list li[data-id='{ident}']"
    lat, lon = m.HOME[0] + 0.0021, m.HOME[1] + 0.0013
    for seq in range(4):
        platform.publish(m.fix(ASSET, CAMERA, ident, lat + seq * 1e-5, lon, seq=seq, speed=1.5, heading=10.0))
    page.wait_for_selector(f"{row} .ev-phase[data-phase='new'], {row} .ev-phase[data-phase='update']", timeout=5000)
    assert page.locator(row).count() == 1
    meta = page.locator(f"{row} .ev-meta").inner_text()
    assert f"{ASSET}/{CAMERA}" in meta and "1.5 m/s" in meta and "10\u00b0" in meta
    assert "\u2013" in page.locator(f"{row} .ev-seen").inner_text()  # first to last seen, with the duration
    page.wait_for_selector(row, state="detached", timeout=(END_S + 8) * 1000)  # ended: hidden by default
    page.check("#filter-ended")
    page.wait_for_selector(f"{row}.ended .ev-phase[data-phase='end']", timeout=2000)
    assert page.locator(row).count() == 1
    page.uncheck("#filter-ended")
    assert page.locator(row).count() == 0
