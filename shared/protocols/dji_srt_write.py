"""Writing DJI-style .SRT telemetry in each variant the reader handles (for tests and the simulator)."""

from __future__ import annotations

import logging
from enum import StrEnum

from shared.protocols.dji_srt import SrtRecord

logger = logging.getLogger(__name__)


class SrtVariant(StrEnum):
    """The on-disk layouts of DJI SRT telemetry."""

    LEGACY = "legacy"
    """Phantom 3/4, Mavic Pro: HOME(...) / GPS(...) BAROMETER lines."""
    BRACKET_ALTITUDE = "bracket_altitude"
    """Mavic 2: ``[latitude : x] [longtitude : y] [altitude: z]`` with spaced colons and the typo."""
    BRACKET_REL_ABS = "bracket_rel_abs"
    """Mini 2, Air 2S, Mavic 3: ``[rel_alt: a abs_alt: b]``."""
    BRACKET_GIMBAL = "bracket_gimbal"
    """Enterprise models: rel/abs altitude plus ``[gb_yaw ...]`` gimbal angles and digital zoom."""
    MINI = "mini"
    """Mavic Mini: one comma-separated line, no clock."""
    P4RTK = "p4rtk"
    """Phantom 4 Pro / RTK: one comma-separated line with speeds, aircraft and gimbal attitude, no clock."""
    MATRICE = "matrice"
    """Matrice 200/300: a clock line, then ``GPS(lat,lon,altM) BAROMETER:hM`` (latitude first)."""
    BRACKET_UNTIMED = "bracket_untimed"
    """Mavic 2 firmware without ``-->`` timing lines: a cue number, a clock line, the brackets."""


def _timing(seconds: float) -> str:
    ms = round(seconds * 1000)
    h, rest = divmod(ms, 3_600_000)
    m, rest = divmod(rest, 60_000)
    s, ms = divmod(rest, 1000)
    return f"{h:02d}:{m:02d}:{s:02d},{ms:03d}"


def _f(value: float | None, digits: int) -> str:
    return f"{0.0 if value is None else value:.{digits}f}"


def _pry(ypr: tuple[float, float, float] | None) -> str:
    yaw, pitch, roll = ypr or (0.0, 0.0, 0.0)
    return f"({pitch:.1f}\u00b0, {roll:.1f}\u00b0, {yaw:.1f}\u00b0)"


def _body(record: SrtRecord, variant: SrtVariant, frame: int) -> list[str]:
    clock = record.clock
    if variant is SrtVariant.P4RTK:
        return [
            f"F/5.6, SS 400, ISO 100, EV 0, GPS ({_f(record.lon, 6)}, {_f(record.lat, 6)}, 15), "
            f"HOME ({_f(record.home_lon, 6)}, {_f(record.home_lat, 6)}, {_f(record.home_alt_m, 2)}m), "
            f"D {_f(record.distance_m, 2)}m, H {_f(record.rel_alt_m, 2)}m, "
            f"H.S {_f(record.h_speed_m_s, 2)}m/s, V.S {_f(record.v_speed_m_s, 2)}m/s, "
            f"F.PRY {_pry(record.drone_ypr)}, G.PRY {_pry(record.gimbal_ypr)}"
        ]
    if variant is SrtVariant.MATRICE:
        clock_line = [] if clock is None else [clock.strftime("%Y.%m.%d %H:%M:%S")]
        return [*clock_line, f"GPS({_f(record.lat, 4)},{_f(record.lon, 4)},0.0M) BAROMETER:{_f(record.rel_alt_m, 1)}M"]
    if variant is SrtVariant.BRACKET_UNTIMED:
        clock_line = (
            [] if clock is None else [clock.strftime("%Y.%m.%d %H:%M:%S") + f",{clock.microsecond // 1000:03d}"]
        )
        return [
            *clock_line,
            f"[latitude : {_f(record.lat, 4)}] [longtitude : {_f(record.lon, 4)}] [iso : 100] [shutter : 1/60.0] "
            f"[altitude: {_f(record.abs_alt_m, 1)}]",
        ]
    if variant is SrtVariant.LEGACY:
        stamp = "" if clock is None else clock.strftime(" %Y.%m.%d %H:%M:%S")
        return [
            f"HOME({_f(record.home_lon, 4)},{_f(record.home_lat, 4)}){stamp}",
            f"GPS({_f(record.lon, 4)},{_f(record.lat, 4)},{_f(record.gps_alt_m, 0)}) "
            f"BAROMETER:{_f(record.rel_alt_m, 1)}",
            "ISO:100 Shutter:60 EV:0 Fnum:F2.2",
        ]
    if variant is SrtVariant.MINI:
        return [
            f"F/2.8, SS 320, ISO 100, EV 0, DZOOM {_f(record.zoom or 1.0, 3)}, "
            f"GPS ({_f(record.lon, 4)}, {_f(record.lat, 4)}, 18), D 10.00m, H {_f(record.rel_alt_m, 2)}m, "
            "HS 0.00m/s, VS 0.00m/s"
        ]
    lines = [f'<font size="28">FrameCnt: {frame}, DiffTime: 33ms']
    if clock is not None:
        if variant is SrtVariant.BRACKET_ALTITUDE:
            lines.append(clock.strftime("%Y-%m-%d %H:%M:%S") + f",{clock.microsecond // 1000:03d},000")
        else:
            lines.append(clock.strftime("%Y-%m-%d %H:%M:%S") + f".{clock.microsecond // 1000:03d}")
    if variant is SrtVariant.BRACKET_ALTITUDE:
        lines.append(
            "[iso : 100] [shutter : 1/640.0] [fnum : 280] [ev : 0] [ct : 5500] [color_md : default] "
            f"[focal_len : 240] [latitude : {_f(record.lat, 6)}] [longtitude : {_f(record.lon, 6)}] "
            f"[altitude: {_f(record.abs_alt_m, 3)}] </font>"
        )
        return lines
    extra = ""
    if variant is SrtVariant.BRACKET_GIMBAL:
        yaw, pitch, roll = record.gimbal_ypr or (0.0, 0.0, 0.0)
        extra = (
            f" [dzoom_ratio: {round((record.zoom or 1.0) * 10_000)}, delta:0]"
            f" [gb_yaw: {yaw:.1f} gb_pitch: {pitch:.1f} gb_roll: {roll:.1f}]"
        )
    lines.append(
        "[iso: 100] [shutter: 1/640.0] [fnum: 2.8] [ev: 0] [color_md : default] [focal_len: 24.00]"
        f" [latitude: {_f(record.lat, 6)}] [longitude: {_f(record.lon, 6)}]"
        f" [rel_alt: {_f(record.rel_alt_m, 3)} abs_alt: {_f(record.abs_alt_m, 3)}] [ct: 5500]{extra} </font>"
    )
    return lines


def write_srt(records: list[SrtRecord], variant: SrtVariant) -> str:
    """SRT text of the records (cue times from ``start_s``/``end_s``, else 1/30 s apart; none when untimed)."""
    blocks = []
    for n, record in enumerate(records, 1):
        start = record.start_s if record.start_s is not None else (n - 1) / 30
        end = record.end_s if record.end_s is not None else start + 1 / 30
        timing = [] if variant is SrtVariant.BRACKET_UNTIMED else [f"{_timing(start)} --> {_timing(end)}"]
        lines = [str(n), *timing, *_body(record, variant, n)]
        blocks.append("\n".join(lines) + "\n")
    return "\n".join(blocks) + "\n"
