"""Pairing scans by capture time, and the service settings."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import numpy as np
import pytest
from pydantic import ValidationError

from services.usv_fusion.config import FusionSettings
from services.usv_fusion.pairing import ScanPairer
from services.usv_fusion.scan import View
from shared.contracts.common import Attitude, GeoPosition, Pose
from shared.contracts.usv import LidarScanHeader

T0 = datetime(2024, 1, 1, tzinfo=UTC)


def view(usv: str, t_s: float, seq: int = 0) -> View:
    header = LidarScanHeader(
        asset=usv,
        sensor="lidar",
        seq=seq,
        capture_time=T0 + timedelta(seconds=t_s),
        pose=Pose(
            position=GeoPosition(lat=43.3, lon=5.37, alt_m=0.0), platform=Attitude(yaw_deg=0, pitch_deg=0, roll_deg=0)
        ),
        sensor_height_m=1.3,
        n_points=1,
        fields="xyzi",
    )
    return View(header, np.ones((1, 4), np.float32))


def test_scans_pair_within_tolerance_in_group_order() -> None:
    pairer = ScanPairer({"g": ("usv_a", "usv_b")}, tolerance_s=0.05, max_pending=4)
    assert pairer.add(view("usv_b", 0.0)) is None
    pair = pairer.add(view("usv_a", 0.02))
    assert pair is not None and pair.group == "g"
    assert [v.usv for v in pair.views] == ["usv_a", "usv_b"] and pair.skew_s == pytest.approx(0.02)


def test_scans_too_far_apart_do_not_pair_and_old_ones_are_dropped() -> None:
    pairer = ScanPairer({"g": ("usv_a", "usv_b")}, tolerance_s=0.05, max_pending=4)
    assert pairer.add(view("usv_a", 0.0)) is None
    assert pairer.add(view("usv_a", 0.1)) is None
    assert pairer.add(view("usv_b", 0.2)) is None  # 0.1 s from the nearest
    pair = pairer.add(view("usv_b", 0.11))
    assert pair is not None and pair.views[0].header.capture_time == T0 + timedelta(seconds=0.1)
    assert pairer.unpaired == 1  # usv_a at 0.0 can no longer pair
    with pytest.raises(KeyError):
        pairer.add(view("usv_z", 0.0))


def test_pending_scans_are_bounded() -> None:
    pairer = ScanPairer({"g": ("usv_a", "usv_b")}, tolerance_s=0.05, max_pending=2)
    for k in range(5):
        pairer.add(view("usv_a", float(k)))
    assert pairer.unpaired == 3


def test_settings_from_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("INUS_USV_FUSION_GROUPS", '{"north": ["u1", "u2"], "south": ["u3", "u4"]}')
    monkeypatch.setenv("INUS_USV_FUSION_PAIR_TOLERANCE_S", "0.02")
    monkeypatch.setenv("INUS_USV_FUSION_PIPELINE__MODE", "gnss")
    settings = FusionSettings()
    assert settings.group_of("u3") == ("south", ("u3", "u4")) and settings.group_of("x") is None
    assert settings.pair_tolerance_s == 0.02 and settings.pipeline.mode.value == "gnss"


def test_settings_refuse_unknown_fields_and_bad_groups() -> None:
    with pytest.raises(ValidationError):
        FusionSettings(bogus=1)  # type: ignore[call-arg]
    with pytest.raises(ValidationError, match="with itself"):
        FusionSettings(groups={"g": ("a", "a")})
    with pytest.raises(ValidationError, match="groups"):
        FusionSettings(groups={"g": ("a", "b"), "h": ("b", "c")})
