"""Format detection from content and reading any telemetry file to samples and problems."""

from __future__ import annotations

from pathlib import Path

import pytest

from shared.protocols import ProtocolError, detect_format, read_telemetry_bytes, read_telemetry_file
from shared.protocols.dji_srt import SrtRecord
from shared.protocols.dji_srt_write import SrtVariant, write_srt
from shared.protocols.jsonl import dumps_jsonl
from shared.protocols.klv import bcc16
from shared.protocols.mavlink_encode import MavlinkEncoder
from shared.protocols.mpegts_mux import TsKlvMuxer
from shared.protocols.sample import asset_name
from tests.unit.protocols.proto_builders import klv_stream, sample, tlog_stream


def _srt() -> bytes:
    records = [SrtRecord(line=0, lat=45.0, lon=7.0 + i * 1e-4, rel_alt_m=80.0) for i in range(3)]
    return write_srt(records, SrtVariant.MINI).encode()


def _files() -> dict[str, bytes]:
    klv = klv_stream(3)
    one = len(klv) // 3
    return {
        "tlog": tlog_stream(3),
        "klv": klv,
        "mpegts": TsKlvMuxer().mux([(0, klv[i * one : (i + 1) * one]) for i in range(3)]),
        "srt": _srt(),
        "jsonl": dumps_jsonl([sample(i) for i in range(3)]),
    }


@pytest.mark.parametrize("fmt", ["tlog", "klv", "mpegts", "srt", "jsonl"])
def test_each_format_is_detected_and_read(fmt: str, tmp_path: Path) -> None:
    data = _files()[fmt]
    assert detect_format(data) == fmt
    assert detect_format(data[:64]) == fmt or fmt == "mpegts"
    path = tmp_path / f"My Flight #{fmt}.dat"
    path.write_bytes(data)
    samples, problems = read_telemetry_file(path)
    assert len(samples) == 3
    if fmt != "jsonl":
        assert {s.asset for s in samples} == {f"My_Flight_{fmt}"}
    if fmt in ("tlog", "klv", "mpegts", "jsonl"):
        assert problems == []
    assert samples[0].position.lat == pytest.approx(45.0 if fmt == "srt" else sample(0).position.lat, abs=1e-6)


def test_srt_with_bom_and_utf16_is_detected() -> None:
    text = _srt().decode()
    assert detect_format(b"\xef\xbb\xbf" + text.encode()) == "srt"
    assert detect_format(text.encode("utf-16")) == "srt"
    samples, _ = read_telemetry_bytes(text.encode("utf-16"), asset="dji")
    assert len(samples) == 3


def test_unknown_and_raw_mavlink_inputs_are_refused_clearly() -> None:
    with pytest.raises(ProtocolError, match="unrecognised telemetry format"):
        detect_format(b"PK\x03\x04 zip file")
    with pytest.raises(ProtocolError, match="empty input"):
        detect_format(b"")
    raw = MavlinkEncoder().attitude(0, yaw_deg=0, pitch_deg=0, roll_deg=0)
    with pytest.raises(ProtocolError, match=r"raw MAVLink .* \.tlog"):
        detect_format(raw)


def test_damaged_file_gives_samples_and_located_problems(tmp_path: Path) -> None:
    data = bytearray(klv_stream(4))
    one = len(data) // 4
    data[one + 30] ^= 0x10
    path = tmp_path / "damaged.klv"
    path.write_bytes(bytes(data[:-9]))
    samples, problems = read_telemetry_file(path)
    assert len(samples) == 2
    assert [str(p) for p in problems] == [
        f"klv: byte {2 * one - 2}: checksum mismatch: packet says "
        f"0x{int.from_bytes(data[2 * one - 2 : 2 * one], 'big'):04x}, bytes sum to "
        f"0x{bcc16(bytes(data[one : 2 * one - 2])):04x}",
        f"klv: byte {3 * one}: truncated packet at the end ({one - 9} bytes)",
    ]


def test_repeated_problems_are_folded() -> None:
    lines = dumps_jsonl([sample(0)]) + b"{bad\n" * 5
    samples, problems = read_telemetry_bytes(lines, asset="x")
    assert len(samples) == 1
    assert len(problems) == 1 and problems[0].line == 2
    assert problems[0].message.endswith("(and 4 more like it)")


def test_asset_names_from_file_names() -> None:
    assert asset_name("DJI_0001 (copy)") == "DJI_0001_copy"
    assert asset_name("***") == "asset"
    assert len(asset_name("x" * 100)) == 64


def test_format_can_be_forced(tmp_path: Path) -> None:
    path = tmp_path / "t.bin"
    path.write_bytes(tlog_stream(2))
    samples, problems = read_telemetry_file(path, fmt="klv", asset="u")
    assert samples == []
    assert problems and problems[0].fmt == "klv"
