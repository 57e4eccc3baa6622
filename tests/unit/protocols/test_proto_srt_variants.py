"""DJI SRT layouts of other aircraft: Phantom 4 RTK comma lists, Matrice 300 lat-first GPS, untimed Mavic 2 cues."""

from __future__ import annotations

import math
from datetime import UTC, datetime, timedelta

import pytest

from shared.contracts.common import AltitudeReference, AngleFrame
from shared.protocols.dji_srt import SrtLayout, SrtRecord, parse_srt
from shared.protocols.dji_srt_write import SrtVariant, write_srt
from shared.protocols.dji_telemetry import srt_to_telemetry
from shared.protocols.errors import Severity

START = datetime(2021, 4, 2, 15, 0, tzinfo=UTC)


def p4rtk_cue(n: int, lon: float, lat: float, hs: float, fpry: tuple[float, float, float]) -> str:
    """One Phantom 4 RTK cue: attitude written (pitch, roll, yaw) with degree signs."""
    p, r, y = fpry
    return (
        f"{n}\n00:00:{n - 1:02d},000 --> 00:00:{n:02d},000\n"
        f"F/5.6, SS 400, ISO 100, EV 0, GPS ({lon:.6f}, {lat:.6f}, 15), HOME (-58.847500, -34.232700, -57.98m), "
        f"D 698.70m, H 85.80m, H.S {hs:.2f}m/s, V.S -0.10m/s, "
        f"F.PRY ({p:.1f}°, {r:.1f}°, {y:.1f}°), G.PRY (-24.4°, 0.0°, 110.4°)\n\n"
    )


def test_phantom4_rtk_attitude_gimbal_and_speeds() -> None:
    # flying north-north-east at ~12 m/s with the nose at 110 degrees (sideways, rolled left)
    track = [(-58.8517 + 0.000047 * i, -34.2379 + 0.000103 * i) for i in range(4)]
    text = "".join(p4rtk_cue(i + 1, lon, lat, 12.3, (5.0, -21.7, 109.8)) for i, (lon, lat) in enumerate(track))
    records, problems = parse_srt(text)
    assert problems == []
    r = records[0]
    assert r.layout is SrtLayout.COMMA
    assert (r.lon, r.lat) == (-58.8517, -34.2379)
    assert (r.home_lon, r.home_lat, r.home_alt_m) == (-58.8475, -34.2327, -57.98)
    assert (r.distance_m, r.rel_alt_m, r.h_speed_m_s, r.v_speed_m_s) == (698.7, 85.8, 12.3, -0.1)
    assert r.drone_ypr == (109.8, 5.0, -21.7)
    assert r.gimbal_ypr == (110.4, -24.4, 0.0)
    samples, more = srt_to_telemetry(records, "p4", start_time=START)
    assert [p for p in more if p.severity is Severity.DAMAGE] == []
    s = samples[1]
    assert s.platform is not None
    assert (s.platform.yaw_deg, s.platform.pitch_deg, s.platform.roll_deg) == (109.8, 5.0, -21.7)
    assert s.gimbal is not None and s.gimbal.frame is AngleFrame.EARTH
    assert (s.gimbal.yaw_deg, s.gimbal.pitch_deg) == (110.4, -24.4)
    assert s.position.alt_m == 85.8 and s.position.alt_ref is AltitudeReference.HOME
    assert s.velocity is not None
    assert math.hypot(s.velocity.north, s.velocity.east) == pytest.approx(12.3)
    course = math.degrees(math.atan2(s.velocity.east, s.velocity.north))
    expected = math.degrees(math.atan2(0.000047 * math.cos(math.radians(34.2379)), 0.000103))
    assert course == pytest.approx(expected, abs=0.5)  # along the track, not along the nose
    assert s.velocity.down == pytest.approx(0.1)  # V.S -0.1 is a descent


def test_matrice_300_is_latitude_first() -> None:
    text = (
        "1\n00:00:00,000 --> 00:00:01,000\n2022.06.21 16:06:17\nGPS(36.6146,-6.1120,0.0M) BAROMETER:0.3M\n\n"
        "2\n00:00:59,000 --> 00:00:60,000\n2022.06.21 16:07:16\nGPS(36.6153,-6.1130,0.0M) BAROMETER:83.8M\n\n"
    )
    records, problems = parse_srt(text)
    assert problems == []  # DJI's "00:00:60,000" is carried into the minute
    assert records[1].end_s == 60.0
    assert records[0].layout is SrtLayout.MATRICE
    samples, more = srt_to_telemetry(records, "m300")
    assert [(s.position.lat, s.position.lon) for s in samples] == [(36.6146, -6.112), (36.6153, -6.113)]
    assert samples[1].position.alt_m == 83.8 and samples[1].position.alt_ref is AltitudeReference.HOME
    assert samples[0].sample_time == datetime(2022, 6, 21, 16, 6, 17, tzinfo=UTC)
    assert all(s.platform is None for s in samples)
    assert all(p.severity is Severity.NOTE for p in more)


def test_legacy_phantom_stays_longitude_first() -> None:
    text = "1\n00:00:01,000 --> 00:00:02,000\nHOME(131.1660,-25.2088) 2017.07.29 15:18:50\n"
    text += "GPS(131.1661,-25.2089,14) BAROMETER:4.5\nISO:100 Shutter:60 EV: Fnum:2.2 \n\n"
    (record,), _ = parse_srt(text)
    assert record.layout is SrtLayout.LEGACY
    assert (record.lat, record.lon) == (-25.2089, 131.1661)


def test_mavic2_cues_without_timing_lines() -> None:
    text = (
        "1\n2017.08.05 14:11:51,393,525,393,525\n"
        "[latitude : -20.2533] [longtitude : 149.0251] [iso : 100] [shutter : 1/60.0] [altitude: 35.2]\n\n"
        "2\n2017.08.05 14:11:52,393,525,393,525\n"
        "[latitude : -20.2534] [longtitude : 149.0252] [iso : 100] [shutter : 1/60.0] [altitude: 35.6]\n\n"
    )
    records, problems = parse_srt(text)
    assert problems == []
    assert [r.index for r in records] == [1, 2]
    assert all(r.start_s is None and r.layout is SrtLayout.BRACKET for r in records)
    samples, more = srt_to_telemetry(records, "mavic2")
    assert [p.message for p in more] == ["2 cues carry no aircraft attitude; attitude unknown"]
    assert [s.sample_time for s in samples] == [
        datetime(2017, 8, 5, 14, 11, 51, 393_525, tzinfo=UTC),
        datetime(2017, 8, 5, 14, 11, 52, 393_525, tzinfo=UTC),
    ]
    assert (samples[0].position.lat, samples[0].position.lon) == (-20.2533, 149.0251)
    assert samples[1].position.alt_m == 35.6 and samples[1].position.alt_ref is AltitudeReference.MSL


@pytest.mark.parametrize("variant", [SrtVariant.P4RTK, SrtVariant.MATRICE, SrtVariant.BRACKET_UNTIMED])
def test_written_variants_read_back_with_their_axis_order(variant: SrtVariant) -> None:
    clock = datetime(2022, 7, 1, 8, 0, 0)
    originals = [
        SrtRecord(
            line=0,
            start_s=float(i),
            end_s=i + 1.0,
            clock=clock + timedelta(seconds=i),
            lat=-33.8688 + i * 2e-4,  # about 22 m a second, north
            lon=151.2093,
            rel_alt_m=60.0 + i,
            abs_alt_m=110.0 + i,
            home_lat=-33.8688,
            home_lon=151.2093,
            home_alt_m=12.0,
            h_speed_m_s=22.26,
            v_speed_m_s=1.0,
            drone_ypr=(350.0, -12.0, 3.0),
            gimbal_ypr=(351.0, -60.0, 0.0),
        )
        for i in range(4)
    ]
    records, problems = parse_srt(write_srt(originals, variant))
    assert problems == []
    samples, _ = srt_to_telemetry(records, "dji", start_time=datetime(2022, 7, 1, 8, 0, tzinfo=UTC))
    assert len(samples) == 4
    for got, want in zip(samples, originals, strict=True):
        assert got.position.lat == pytest.approx(want.lat, abs=1e-4)
        assert got.position.lon == pytest.approx(want.lon, abs=1e-4)
    if variant is SrtVariant.P4RTK:
        s = samples[2]
        assert s.platform is not None and (s.platform.yaw_deg, s.platform.pitch_deg) == (350.0, -12.0)
        assert s.gimbal is not None and s.gimbal.pitch_deg == -60.0
        assert s.velocity is not None and s.velocity.north == pytest.approx(22.26, abs=0.01)
        assert abs(s.velocity.east) < 0.01 and s.velocity.down == -1.0


def test_hovering_gives_zero_velocity_and_unknown_course_is_a_note() -> None:
    hover = "".join(p4rtk_cue(i + 1, -58.8517, -34.2379, 0.0, (0.0, 0.0, 90.0)) for i in range(3))
    samples, problems = srt_to_telemetry(parse_srt(hover)[0], "p4", start_time=START)
    assert all(s.velocity is not None and s.velocity.north == 0.0 and s.velocity.east == 0.0 for s in samples)
    drift = "".join(p4rtk_cue(i + 1, -58.8517, -34.2379, 3.0, (0.0, 0.0, 90.0)) for i in range(3))
    samples, problems = srt_to_telemetry(parse_srt(drift)[0], "p4", start_time=START)
    assert all(s.velocity is None for s in samples)  # speed without a measurable course: not guessed
    assert any("velocity unknown" in p.message and p.severity is Severity.NOTE for p in problems)


def test_latitude_out_of_range_for_the_layout_is_damage_not_a_sample() -> None:
    text = "1\n00:00:00,000 --> 00:00:01,000\n2022.06.21 16:06:17\nGPS(-120.5,36.6,0.0M) BAROMETER:0.3M\n\n"
    samples, problems = srt_to_telemetry(parse_srt(text)[0], "m300")
    assert samples == []
    assert any(p.severity is Severity.DAMAGE and "lat" in p.message for p in problems)
