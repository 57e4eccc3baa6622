"""DJI SRT telemetry: each variant, written and hand-made, and damaged files that still give samples."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import pytest

from shared.contracts.common import AltitudeReference, AngleFrame
from shared.protocols.dji_srt import SrtRecord, parse_srt
from shared.protocols.dji_srt_write import SrtVariant, write_srt
from shared.protocols.dji_telemetry import srt_to_telemetry

LEGACY = """1
00:00:00,000 --> 00:00:01,000
HOME(113.9539,22.5449) 2017.08.05 14:11:51
GPS(113.9541,22.5451,16) BAROMETER:45.3
ISO:100 Shutter:60 EV:0 Fnum:F2.2

2
00:00:01,000 --> 00:00:02,000
HOME(113.9539,22.5449) 2017.08.05 14:11:52
GPS(113.9542,22.5452,16) BAROMETER:46.1
ISO:100 Shutter:60 EV:0 Fnum:F2.2

"""

MAVIC2 = (
    "1\r\n00:00:00,000 --> 00:00:00,033\r\n"
    '<font size="36">FrameCnt : 1, DiffTime : 33ms\r\n'
    "2019-06-15 14:24:39,089,231\r\n"
    "[iso : 100] [shutter : 1/640.0] [fnum : 280] [ev : 0] [ct : 5500] [color_md : default] "
    "[focal_len : 240] [latitude : 22.123456] [longtitude : 113.123456] [altitude: 120.300] </font>\r\n\r\n"
)

BRACKET = """1
00:00:00,000 --> 00:00:00,033
<font size="28">FrameCnt: 1, DiffTime: 33ms
2021-09-10 10:15:30.123
[iso : 100] [shutter : 1/640.0] [fnum : 280] [ev : 0] [ct : 5500] [color_md : default] [focal_len : 240] \
[latitude: 22.123456] [longitude: 113.123456] [rel_alt: 42.100 abs_alt: 120.300] \
[gb_yaw : 12.3 gb_pitch : -45.0 gb_roll : 0.0] </font>

"""

MINI = """1
00:00:00,000 --> 00:00:01,000
F/2.8, SS 320, ISO 100, EV 0, DZOOM 1.000, GPS (113.1234, 22.1234, 18), D 10.1m, H 30.2m, HS 0.0m/s, VS 0.0m/s

2
00:00:01,000 --> 00:00:02,000
F/2.8, SS 320, ISO 100, EV 0, DZOOM 2.000, GPS (113.1235, 22.1235, 18), D 11.0m, H 31.0m, HS 1.0m/s, VS 0.0m/s

"""


def _read(text: str | bytes, **kwargs: object) -> tuple[list, list[str]]:
    records, problems = parse_srt(text)
    samples, more = srt_to_telemetry(records, "dji", **kwargs)  # type: ignore[arg-type]
    return samples, [str(p) for p in problems + more]


def test_legacy_home_gps_barometer() -> None:
    records, problems = parse_srt(LEGACY)
    assert problems == []
    first = records[0]
    assert (first.lat, first.lon, first.rel_alt_m, first.gps_alt_m) == (22.5451, 113.9541, 45.3, 16.0)
    assert (first.home_lat, first.home_lon) == (22.5449, 113.9539)
    assert first.clock == datetime(2017, 8, 5, 14, 11, 51)
    samples, _ = srt_to_telemetry(records, "dji")
    assert samples[1].position.alt_m == 46.1 and samples[1].position.alt_ref is AltitudeReference.HOME
    assert samples[1].sample_time == datetime(2017, 8, 5, 14, 11, 52, tzinfo=UTC)


def test_mavic2_crlf_spaced_colons_and_longtitude_typo() -> None:
    samples, problems = _read(MAVIC2)
    (s,) = samples
    assert (s.position.lat, s.position.lon, s.position.alt_m) == (22.123456, 113.123456, 120.3)
    assert s.position.alt_ref is AltitudeReference.MSL
    assert s.sample_time == datetime(2019, 6, 15, 14, 24, 39, 89_231, tzinfo=UTC)
    assert s.platform is None
    assert problems == ["srt: line 1: 1 cues carry no aircraft attitude; attitude unknown"]


def test_bracketed_rel_abs_and_earth_frame_gimbal() -> None:
    records, _ = parse_srt(BRACKET)
    assert records[0].values["iso"] == "100" and records[0].values["color_md"] == "default"
    samples, _ = _read(BRACKET)
    (s,) = samples
    assert s.position.alt_m == 42.1 and s.position.alt_ref is AltitudeReference.HOME
    assert s.gimbal is not None and s.gimbal.frame is AngleFrame.EARTH
    assert (s.gimbal.yaw_deg, s.gimbal.pitch_deg) == (12.3, -45.0)
    assert s.platform is None  # the gimbal is earth-referenced: the aircraft's attitude is not made up
    (absolute,), _ = _read(BRACKET, prefer_absolute=True)
    assert absolute.position.alt_m == 120.3 and absolute.position.alt_ref is AltitudeReference.MSL


def test_clock_lines_are_read_in_the_given_zone() -> None:
    (s,), _ = _read(BRACKET, utc_offset=timedelta(hours=8))
    assert s.sample_time == datetime(2021, 9, 10, 2, 15, 30, 123_000, tzinfo=UTC)


def test_mavic_mini_comma_list_without_clock() -> None:
    start = datetime(2020, 3, 1, 12, 0, tzinfo=UTC)
    samples, problems = _read(MINI, start_time=start)
    assert [s.sample_time for s in samples] == [start, start + timedelta(seconds=1)]
    assert (samples[0].position.lat, samples[0].position.lon) == (22.1234, 113.1234)
    assert samples[0].position.alt_m == 30.2 and samples[0].position.alt_ref is AltitudeReference.HOME
    assert samples[1].camera is not None and samples[1].camera.zoom == 2.0
    assert not any("1970" in p for p in problems)
    _, no_start = _read(MINI)
    assert "srt: no clock time in the file; times count from 1970-01-01 (give a start time)" in no_start


@pytest.mark.parametrize("variant", list(SrtVariant))
def test_every_written_variant_reads_back(variant: SrtVariant) -> None:
    clock = datetime(2022, 7, 1, 8, 0, 0)
    originals = [
        SrtRecord(
            line=0,
            clock=clock + timedelta(milliseconds=33 * i),
            lat=-33.8688 + i * 1e-4,
            lon=151.2093,
            rel_alt_m=60.0 + i,
            abs_alt_m=110.0 + i,
            gps_alt_m=110.0,
            home_lat=-33.8688,
            home_lon=151.2093,
            gimbal_ypr=(45.0, -60.0, 0.0),
            zoom=1.5,
        )
        for i in range(4)
    ]
    records, problems = parse_srt(write_srt(originals, variant))
    assert problems == []
    assert len(records) == 4
    digits = 4 if variant in (SrtVariant.LEGACY, SrtVariant.MINI) else 6
    for got, want in zip(records, originals, strict=True):
        assert got.lat == pytest.approx(want.lat, abs=10**-digits)
        assert got.lon == pytest.approx(want.lon, abs=10**-digits)
    samples, _ = srt_to_telemetry(records, "dji", start_time=datetime(2022, 7, 1, 8, 0, tzinfo=UTC))
    assert len(samples) == 4
    assert [s.sample_time for s in samples] == sorted(s.sample_time for s in samples)
    if variant is SrtVariant.BRACKET_GIMBAL:
        assert samples[0].gimbal is not None and samples[0].gimbal.pitch_deg == -60.0
        assert samples[0].camera is not None and samples[0].camera.zoom == 1.5
    if variant is SrtVariant.BRACKET_ALTITUDE:
        assert samples[2].position.alt_m == pytest.approx(112.0)


def test_damaged_file_yields_the_readable_cues_and_line_numbered_problems() -> None:
    good = write_srt(
        [
            SrtRecord(line=0, start_s=i, end_s=i + 1, clock=datetime(2022, 1, 1, 0, 0, i), lat=45, lon=7, rel_alt_m=50)
            for i in range(5)
        ],
        SrtVariant.BRACKET_REL_ABS,
    )
    lines = good.splitlines()
    lines[1] = "00:00:0x,000 --> 00:00:01,000"  # bad timing, cue 1 still has its clock line
    lines[10] = lines[10].replace("[latitude: 45.000000] ", "")  # cue 2 loses its latitude
    lines[15] = "2022-13-45 25:61:00.000"  # cue 3: impossible clock, timed from the other cues instead
    lines.insert(0, "@@ not srt @@")
    text = "\n".join(lines)[:-40]  # cut inside the last cue, no final newline
    samples, problems = _read(text.encode())
    assert [s.sample_time.second for s in samples] == [0, 2, 3]
    assert "srt: line 1: text before the first cue; ignored" in problems
    assert "srt: line 3: bad cue timing '00:00:0x,000 --> 00:00:01,000'" in problems
    assert "srt: line 8: cue without a position" in problems
    assert "srt: line 14: bad clock time '2022-13-45 25:61:00.000'" in problems
    assert "srt: line 14: cue without a usable time" not in problems
    assert "srt: line 30: file ends in the middle of a line; that line is ignored" in problems
    assert "srt: line 26: cue without a position" in problems


def test_bytes_that_are_not_utf8_are_reported_with_their_line() -> None:
    samples, problems = _read(LEGACY.replace("ISO:100", "ISO:\udcff").encode("utf-8", "surrogateescape"))
    assert len(samples) == 2
    assert "srt: line 5: bytes that are not UTF-8 (replaced)" in problems


def test_cue_cut_after_its_timing_line() -> None:
    records, problems = parse_srt(LEGACY + "3\n00:00:02,000 --> 00:00:03,000\n")
    assert len(records) == 2
    assert [str(p) for p in problems] == ["srt: line 13: cue without telemetry text (cut short?)"]


def test_garbage_never_raises() -> None:
    nan = "1\n0:0:0,0 --> 0:0:1,0\n[latitude: nan] [longitude: 7] [rel_alt: 1] [gb_yaw: nan gb_pitch: 1 gb_roll: 2]\n"
    for text in (
        nan,
        nan.replace("latitude: nan", "latitude: 45"),
        "",
        "\n\n",
        "-->",
        "1\n2\n3\n",
        "\x00\x01\x02 --> [[[]]] GPS((",
        "99999999999999999999:00:00,0 --> 0:0:0,0",
    ):
        records, problems = parse_srt(text)
        samples, more = srt_to_telemetry(records, "dji")
        assert samples == []
        assert isinstance(problems + more, list)


def test_zero_position_means_no_fix() -> None:
    samples, problems = _read(LEGACY.replace("GPS(113.9541,22.5451,16)", "GPS(0.0,0.0,0)"))
    assert len(samples) == 1
    assert "srt: line 1: cue without a GPS fix (0, 0)" in problems
