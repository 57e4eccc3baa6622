"""Configuration from the environment: nested models, discriminated grounds, validation."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import ValidationError

from services.localization.config import (
    AnchorPoint,
    AnchorSettings,
    GridGround,
    HomeGround,
    LocalizationSettings,
)
from services.localization.surfaces import Grounds, NoGround
from shared.contracts.common import ObjectClass
from shared.geometry.surface import HomeAltitude


def test_settings_come_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("INUS_LOCALIZATION_GROUND", '{"kind": "grid", "path": "/data/dem.npz", "sigma_m": 2}')
    monkeypatch.setenv("INUS_LOCALIZATION_ERRORS__PIXEL_PX", "2.5")
    monkeypatch.setenv("INUS_LOCALIZATION_CAMERAS", '{"mast1/thermal": {"hfov_deg": 32, "mount": {"pitch_deg": -7}}}')
    monkeypatch.setenv("INUS_LOCALIZATION_HOMES", '{"uav1": 271.5}')
    s = LocalizationSettings()
    assert s.ground == GridGround(kind="grid", path=Path("/data/dem.npz"), sigma_m=2.0)
    assert s.errors.pixel_px == 2.5 and s.errors.gnss_horizontal_m == 1.0
    assert s.camera("mast1", "thermal").hfov_deg == 32.0
    assert s.camera("uav1", "rgb").hfov_deg is None
    assert s.homes == {"uav1": 271.5}
    assert s.share_group == "localization"


def test_unknown_fields_and_bad_values_are_refused() -> None:
    with pytest.raises(ValidationError):
        LocalizationSettings(shared_group="x")  # type: ignore[call-arg]
    with pytest.raises(ValidationError):
        LocalizationSettings(cameras={"uav1": {}})
    with pytest.raises(ValidationError):
        LocalizationSettings(ground={"kind": "plane", "height_m": 3})
    with pytest.raises(ValidationError, match="height_m"):
        AnchorSettings(point=AnchorPoint.CONTACT)


def test_anchor_overrides_keep_the_other_classes_defaults() -> None:
    s = LocalizationSettings(anchors={ObjectClass.VEHICLE: AnchorSettings(point=AnchorPoint.BOTTOM)})
    assert s.anchors[ObjectClass.VEHICLE].point is AnchorPoint.BOTTOM
    assert s.anchors[ObjectClass.PERSON].point is AnchorPoint.CONTACT
    assert set(s.anchors) == set(ObjectClass)


def test_grounds_are_built_and_bad_grids_stop_the_start(tmp_path: Path) -> None:
    home = Grounds(LocalizationSettings(ground=HomeGround(kind="home", offset_m=2.0), homes={"uav1": 100.0}))
    assert home.surface("uav1", "rgb") == (HomeAltitude(100.0, 2.0), 1.0)
    with pytest.raises(NoGround, match="no home height"):
        home.surface("uav2", "rgb")
    (tmp_path / "msl.npz").write_bytes(b"not a grid")
    bad = Grounds(LocalizationSettings(ground=GridGround(kind="grid", path=tmp_path / "msl.npz")))
    with pytest.raises(NoGround, match="cannot be used"):
        bad.preload()
