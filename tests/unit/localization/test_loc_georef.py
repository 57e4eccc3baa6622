"""``inus georef``: the platform's ground points of ST 0601 samples beside the sensor's own frame centre and corners."""

from __future__ import annotations

import io
import json
from datetime import UTC, datetime, timedelta
from pathlib import Path

import pytest

from services.localization.georef_cli import run
from services.sim.world.footprint import sensor_view
from shared.contracts.common import AltitudeReference, AngleFrame, Attitude, CameraState, GeoPosition, GimbalAttitude
from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.geometry.camera import Intrinsics
from shared.geometry.projection import CameraPose
from shared.geometry.rotation import Attitude as GeoAttitude
from shared.geometry.surface import EllipsoidHeight
from shared.protocols.klv_telemetry import telemetry_to_local_set
from shared.protocols.st0601 import encode_local_set

T0 = datetime(2026, 6, 1, 12, 0, 0, tzinfo=UTC)
N_GEOID = 38.0
GROUND_MSL = 240.0
WIDTH, HEIGHT, HFOV = 1280, 720, 60.0
LENS = Intrinsics.from_hfov(WIDTH, HEIGHT, HFOV)


def samples(count: int = 12, azimuth_error_deg: float = 0.0) -> list[Telemetry]:
    """A UAV turning over flat ground, its sensor looking aside and down; footprints by forward projection."""
    ground = EllipsoidHeight(GROUND_MSL + N_GEOID)
    out = []
    for k in range(count):
        lat, lon, alt_msl = 38.10 + 1e-4 * k, 23.78 + 2e-4 * k, 420.0 + k
        heading, pitch, roll = (30.0 + 7 * k) % 360.0, 3.0 - 0.5 * k, -2.0 + 0.4 * k
        az, el, s_roll = 20.0 + 2 * k, -50.0 + k, 1.0
        pose = CameraPose.from_platform(
            lat, lon, alt_msl + N_GEOID, GeoAttitude(heading, pitch, roll), GeoAttitude(az, el, s_roll), "platform"
        )
        looks = sensor_view(pose, LENS, ground).contract_fields(N_GEOID)
        out.append(
            Telemetry(
                asset="uav1",
                sample_time=T0 + timedelta(seconds=k),
                source=TelemetrySource.SIM,
                position=GeoPosition(lat=lat, lon=lon, alt_m=alt_msl, alt_ref=AltitudeReference.MSL),
                platform=Attitude(yaw_deg=heading, pitch_deg=pitch, roll_deg=roll),
                gimbal=GimbalAttitude(
                    yaw_deg=az + azimuth_error_deg, pitch_deg=el, roll_deg=s_roll, frame=AngleFrame.PLATFORM
                ),
                camera=CameraState(hfov_deg=LENS.hfov_deg, vfov_deg=LENS.vfov_deg),
                **looks,  # type: ignore[arg-type]
            )
        )
    return out


def write_klv(path: Path, items: list[Telemetry]) -> Path:
    path.write_bytes(b"".join(encode_local_set(telemetry_to_local_set(s)) for s in items))
    return path


def georef(*argv: str) -> tuple[int, list[str], str]:
    out, err = io.StringIO(), io.StringIO()
    code = run(list(argv), out, err)
    return code, out.getvalue().splitlines(), err.getvalue()


def test_platform_points_match_a_self_consistent_sensor(tmp_path: Path) -> None:
    path = write_klv(tmp_path / "flight.klv", samples())
    code, lines, err = georef(str(path), "--json", "--size", f"{WIDTH}x{HEIGHT}", "--ground", "reported")
    assert code == 0, err
    rows = [json.loads(line) for line in lines[:-1]]
    summary = json.loads(lines[-1])["summary"]
    assert summary["georeferenced"] == summary["samples"] == 12
    for row in rows:
        assert row["refused"] is None
        # ST 0601's integers (0.3 m of sensor altitude, 0.005 deg of heading) limit the agreement
        assert row["centre"]["distance_m"] < 0.2 * 1e-2 * row["slant_range_m"]
        for corner in row["corners"].values():
            assert corner["distance_m"] < 0.5 * 1e-2 * row["slant_range_m"]
        assert row["self_consistency_m"] < 0.5
        assert row["platform_range_m"] == pytest.approx(row["slant_range_m"], abs=1.0)
    assert summary["centre_fraction_of_slant_range"]["median"] < 0.01


def test_a_wrong_sensor_azimuth_shows_and_can_fail_the_run(tmp_path: Path) -> None:
    path = write_klv(tmp_path / "off.klv", samples(azimuth_error_deg=3.0))
    size = f"{WIDTH}x{HEIGHT}"
    code, lines, err = georef(str(path), "--json", "--size", size, "--ground", "reported", "--fail-above", "1")
    summary = json.loads(lines[-1])["summary"]
    assert summary["centre_fraction_of_slant_range"]["median"] > 0.02
    assert code == 1 and "median centre distance" in err


def test_pixels_and_text_output(tmp_path: Path) -> None:
    path = write_klv(tmp_path / "flight.klv", samples(3))
    centre = f"{(WIDTH - 1) / 2},{(HEIGHT - 1) / 2}"
    code, lines, _ = georef(str(path), "--size", f"{WIDTH}x{HEIGHT}", "--ground", "reported", "--pixel", centre)
    assert code == 0
    first = lines[0]
    assert first.startswith("2026-06-01T12:00:00+00:00  centre ") and "reported " in first and "% of" in first
    centre_text = first.split("centre ")[1].split(" ")[:2]
    assert first.split(f"pixel {centre.replace('.0', '')} ")[1].split(" ")[:2] == centre_text
    assert any(line.startswith("centre distance / slant range: median ") for line in lines)
    assert "3 of 3 samples georeferenced" in lines


def test_samples_that_cannot_be_georeferenced_say_why(tmp_path: Path) -> None:
    bare = [s.model_copy(update={"camera": None}) for s in samples(2)]
    path = write_klv(tmp_path / "nofov.klv", bare)
    code, lines, _ = georef(str(path), "--ground", "reported")
    assert code == 2
    assert "not georeferenced: no interior orientation" in lines[0]
    code, lines, _ = georef(str(path), "--ground", "reported", "--hfov", str(HFOV), "--size", f"{WIDTH}x{HEIGHT}")
    assert code == 0 and "2 of 2 samples georeferenced" in lines


def test_configured_ground_and_dem(tmp_path: Path) -> None:
    path = write_klv(tmp_path / "flight.klv", samples(4))
    size = f"{WIDTH}x{HEIGHT}"
    ellipsoid = str(GROUND_MSL + N_GEOID)
    code, lines, _ = georef(str(path), "--json", "--size", size, "--ground", ellipsoid, "--geoid-undulation", "38")
    assert code == 0
    summary = json.loads(lines[-1])["summary"]
    assert summary["centre_fraction_of_slant_range"]["max"] < 5e-4
    code, lines, _ = georef(str(path), "--size", size)  # MSL altitudes and no geoid height: refused
    assert code == 2
    assert "not georeferenced: pose altitude is above mean sea level and no geoid_undulation_m" in lines[0]
    code, lines, _ = georef(str(path), "--size", size, "--geoid-undulation", "38")  # no ground configured
    assert code == 2
    assert "not georeferenced: no ground surface configured" in lines[0]
