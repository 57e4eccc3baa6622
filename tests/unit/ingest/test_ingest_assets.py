"""The asset file: the example validates; bad files give file:line, the field and the reason."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest
from pydantic import ValidationError

from services.ingest.assets import (
    AssetConfig,
    AssetsFile,
    FileSource,
    MavlinkUdpTelemetry,
    MpegTsUdpSource,
    SimSource,
)
from services.ingest.assets_loader import AssetsFileError, load_assets, parse_assets

EXAMPLE = Path(__file__).resolve().parents[3] / "services" / "ingest" / "assets.example.yaml"

GOOD = """
assets:
  - name: uav1
    kind: uav
    telemetry: {kind: mavlink_udp, port: 14560}
    cameras:
      - name: rgb
        source: {kind: file, path: clip.mp4, loop: true}
        analysis_rate_hz: 5
"""


def problems_of(text: str, tmp_path: Path) -> list[str]:
    with pytest.raises(AssetsFileError) as info:
        parse_assets(text, tmp_path / "assets.yaml")
    return info.value.problems


def test_example_file_validates() -> None:
    loaded = load_assets(EXAMPLE)
    names = [a.name for a in loaded.config.assets]
    assert names == ["uav1", "mast1", "sim_uav", "sim_mast"]
    assert isinstance(loaded.config.assets[0].telemetry, MavlinkUdpTelemetry)
    assert loaded.config.assets[2].simulated and isinstance(loaded.config.assets[2].cameras[0].source, SimSource)


def test_good_file_resolves_paths_next_to_it(tmp_path: Path) -> None:
    loaded = parse_assets(GOOD, tmp_path / "assets.yaml")
    source = loaded.config.assets[0].cameras[0].source
    assert isinstance(source, FileSource) and source.loop
    assert loaded.resolve(source.path) == tmp_path / "clip.mp4"


def test_unknown_key_names_line_field_and_reason(tmp_path: Path) -> None:
    text = GOOD.replace("loop: true", "lopp: true")
    (problem,) = problems_of(text, tmp_path)
    assert problem.startswith("assets.yaml:8: assets[0](uav1).cameras[0](rgb).source.lopp:")
    assert "Extra inputs are not permitted" in problem


def test_several_problems_are_all_reported(tmp_path: Path) -> None:
    text = GOOD.replace("port: 14560", "port: 99999").replace("kind: file", "kind: webcam")
    text += "  - name: bad name\n    kind: boat\n    cameras: []\n"
    problems = problems_of(text, tmp_path)
    assert any(p.startswith("assets.yaml:5: assets[0](uav1).telemetry.port:") for p in problems)
    assert any("source" in p and "'webcam'" in p for p in problems)
    assert any("assets[1](bad name).name" in p and "pattern" in p for p in problems)
    assert any("assets[1](bad name).kind" in p for p in problems)
    assert any("assets[1](bad name).cameras" in p and "at least 1" in p for p in problems)


def test_yaml_syntax_error_gives_line_and_column(tmp_path: Path) -> None:
    (problem,) = problems_of("assets:\n  - name: x\n   kind: uav\n", tmp_path)
    assert problem.startswith("assets.yaml:3:4: not valid YAML")


@pytest.mark.parametrize(
    ("change", "reason"),
    [
        (lambda t: t + "      - name: rgb\n        source: {kind: sim}\n", "camera names must be unique"),
        (lambda t: t + "      - name: sim\n        source: {kind: sim}\n", "only sim cameras"),
        (lambda t: t.replace("kind: file, path: clip.mp4, loop: true", "kind: sim"), "remove telemetry"),
        (lambda t: t + "        zoom: {mode: mavlink}\n", "give autopilot"),
        (lambda t: t + "        retry_min_s: 10\n        retry_max_s: 1\n", "retry_max_s must be >= retry_min_s"),
    ],
)
def test_cross_field_rules(tmp_path: Path, change: Callable[[str], str], reason: str) -> None:
    problems = problems_of(change(GOOD), tmp_path)
    assert any(reason in p for p in problems), problems


def test_two_assets_on_one_udp_port(tmp_path: Path) -> None:
    text = GOOD + GOOD.split("assets:\n")[1].replace("uav1", "uav2")
    problems = problems_of(text, tmp_path)
    assert any("both listen on UDP port 14560" in p for p in problems)


def test_missing_telemetry_file_and_bad_calibration(tmp_path: Path) -> None:
    (tmp_path / "cal.json").write_text(json.dumps({"width": 640, "height": 480, "fx": -1, "fy": 1, "cx": 1, "cy": 1}))
    text = GOOD.replace("{kind: mavlink_udp, port: 14560}", "{kind: tlog, path: gone.tlog}")
    text += "        calibration: cal.json\n"
    problems = problems_of(text, tmp_path)
    assert any("assets[0](uav1).telemetry.path: no such file" in p for p in problems)
    assert any("cameras[0](rgb).calibration: bad calibration: fx" in p for p in problems)


def test_unreadable_file(tmp_path: Path) -> None:
    with pytest.raises(AssetsFileError, match="cannot read"):
        load_assets(tmp_path / "absent.yaml")


def test_demo_file_opens_the_simulators_assets_as_real_sources() -> None:
    loaded = load_assets(EXAMPLE.with_name("assets.demo.yaml"))
    assert [(a.name, [c.name for c in a.cameras]) for a in loaded.config.assets] == [
        ("uav1", ["rgb"]),
        ("mast1", ["thermal"]),
    ]
    assert not any(a.simulated for a in loaded.config.assets)
    assert all(isinstance(c.source, MpegTsUdpSource) for a in loaded.config.assets for c in a.cameras)
    assert [a.telemetry.kind for a in loaded.config.assets if a.telemetry] == ["mavlink_udp", "stream_klv"]
    assert {a.commands for a in loaded.config.assets} == {"asset"}  # the simulator answers its commands


def test_stream_klv_telemetry_needs_a_transport_stream_camera() -> None:
    camera = {"name": "rgb", "source": {"kind": "stream", "url": "rtsp://10.0.0.5/main"}}
    with pytest.raises(ValidationError, match="mpegts_udp"):
        AssetConfig.model_validate(
            {"name": "u", "kind": "uav", "telemetry": {"kind": "stream_klv"}, "cameras": [camera]}
        )


def test_a_video_port_and_a_telemetry_port_may_not_meet() -> None:
    assets = [
        {
            "name": "a",
            "kind": "uav",
            "telemetry": {"kind": "mavlink_udp", "port": 5600},
            "cameras": [{"name": "rgb", "source": {"kind": "stream", "url": "rtsp://x/y"}}],
        },
        {"name": "b", "kind": "uav", "cameras": [{"name": "rgb", "source": {"kind": "mpegts_udp", "port": 5600}}]},
    ]
    with pytest.raises(ValidationError, match="a and b/rgb both listen on UDP port 5600"):
        AssetsFile.model_validate({"assets": assets})
