"""Fuzzing every parser with random, truncated and mutated bytes: nothing but ProtocolError escapes."""

from __future__ import annotations

import contextlib
from datetime import UTC, datetime

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from shared.protocols.detect import detect_format
from shared.protocols.dji_srt import SrtRecord, parse_srt
from shared.protocols.dji_srt_write import SrtVariant, write_srt
from shared.protocols.dji_telemetry import srt_to_telemetry
from shared.protocols.errors import ProtocolError
from shared.protocols.jsonl import dumps_jsonl, parse_jsonl
from shared.protocols.klv_stream import KlvStreamReader
from shared.protocols.klv_telemetry import KlvTelemetryDecoder
from shared.protocols.mavlink_decode import MavlinkTelemetryDecoder
from shared.protocols.mpegts import TsKlvDemuxer
from shared.protocols.mpegts_mux import TsKlvMuxer
from shared.protocols.reader import read_telemetry_bytes
from shared.protocols.st0601 import decode_local_set
from tests.unit.protocols.proto_builders import klv_stream, sample, tlog_stream
from tests.unit.protocols.proto_logs import dataflash_log, flight, ulog_log

FUZZ = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
KLV = klv_stream(3)
TLOG = tlog_stream(3)
TS = TsKlvMuxer().mux([(0, KLV[: len(KLV) // 3]), (3000, KLV[len(KLV) // 3 :])])
_SRT_RECORD = SrtRecord(
    line=0, clock=datetime(2022, 1, 1), lat=45.0, lon=7.0, rel_alt_m=10.0, abs_alt_m=90.0, gimbal_ypr=(1.0, -2.0, 0.0)
)
SRT = "".join(write_srt([_SRT_RECORD, _SRT_RECORD], variant) for variant in SrtVariant)
JSONL = dumps_jsonl([sample(0), sample(1)])
DATAFLASH = dataflash_log(flight(0.6))
ULOG = ulog_log(flight(0.6))
VALID = {
    "klv": KLV,
    "tlog": TLOG,
    "mpegts": TS,
    "srt": SRT.encode(),
    "jsonl": JSONL,
    "dataflash": DATAFLASH,
    "ulog": ULOG,
}


@st.composite
def mutated(draw: st.DrawFn, original: bytes) -> bytes:
    """``original`` truncated, with bytes flipped, inserted or deleted."""
    data = bytearray(original)
    for _ in range(draw(st.integers(0, 4))):
        op = draw(st.sampled_from(["flip", "insert", "delete", "truncate"]))
        at = draw(st.integers(0, max(0, len(data) - 1)))
        if op == "flip" and data:
            data[at] ^= draw(st.integers(1, 255))
        elif op == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=12))
        elif op == "delete":
            del data[at : at + draw(st.integers(1, 12))]
        else:
            del data[at:]
    return bytes(data)


def any_bytes(fmt: str) -> st.SearchStrategy[bytes]:
    return st.one_of(st.binary(max_size=600), mutated(VALID[fmt]))


def _chunks(data: bytes, size: int) -> list[bytes]:
    return [data[i : i + size] for i in range(0, len(data), size)] or [b""]


@FUZZ
@given(data=any_bytes("klv"))
def test_local_set_decoder_raises_only_protocol_errors(data: bytes) -> None:
    with contextlib.suppress(ProtocolError):
        decode_local_set(data)


@FUZZ
@given(data=any_bytes("klv"), chunk=st.integers(1, 200))
def test_klv_stream_reader_never_raises(data: bytes, chunk: int) -> None:
    reader = KlvStreamReader()
    decoder = KlvTelemetryDecoder("fuzz")
    for part in _chunks(data, chunk):
        for offset, ls in reader.feed(part):
            decoder.push(ls, offset=offset)
    reader.finish()


@FUZZ
@given(data=any_bytes("mpegts"), chunk=st.integers(1, 400))
def test_ts_demuxer_never_raises(data: bytes, chunk: int) -> None:
    demuxer = TsKlvDemuxer()
    for part in _chunks(data, chunk):
        demuxer.feed(part)
    demuxer.finish()


@FUZZ
@given(data=any_bytes("tlog"), chunk=st.integers(1, 300))
def test_mavlink_decoder_never_raises_on_tlog_or_datagrams(data: bytes, chunk: int) -> None:
    tlog, udp = MavlinkTelemetryDecoder("fuzz"), MavlinkTelemetryDecoder("fuzz")
    for part in _chunks(data, chunk):
        tlog.feed_tlog(part)
        udp.feed_datagram(part[8:], datetime(2024, 1, 1, tzinfo=UTC))
    tlog.finish()
    udp.finish()


@FUZZ
@given(data=st.one_of(any_bytes("srt"), st.text(max_size=400).map(str.encode)))
def test_srt_parser_never_raises(data: bytes) -> None:
    records, _ = parse_srt(data)
    srt_to_telemetry(records, "fuzz")


SRT_TOKENS = [
    "1",
    "\n",
    " ",
    "00:00:01,000 --> 00:00:02,000",
    "0:0:0,0 -->",
    "[",
    "]",
    "latitude:",
    "longtitude :",
    "rel_alt:",
    "abs_alt:",
    "altitude:",
    "gb_yaw:",
    "gb_pitch:",
    "gb_roll:",
    "drone_yaw:",
    "drone_pitch:",
    "drone_roll:",
    "dzoom_ratio:",
    "45.5",
    "-7",
    "0",
    "nan",
    "inf",
    "-inf",
    "1e400",
    "99999999",
    "GPS(",
    "HOME(",
    ",",
    ")",
    "BAROMETER:",
    "H 3m",
    "DZOOM 0",
    "2022-01-01 00:00:00.123",
    "9999-12-31 23:59:59",
    "<font>",
]


@FUZZ
@given(tokens=st.lists(st.sampled_from(SRT_TOKENS), max_size=80), start=st.booleans())
def test_srt_grammar_fuzz_never_raises(tokens: list[str], start: bool) -> None:
    records, _ = parse_srt("".join(tokens))
    when = datetime(9999, 12, 31, 23, 59, tzinfo=UTC) if start else None
    srt_to_telemetry(records, "fuzz", start_time=when)


@FUZZ
@given(data=st.one_of(any_bytes("jsonl"), st.text(max_size=300).map(str.encode)))
def test_jsonl_parser_never_raises(data: bytes) -> None:
    parse_jsonl(data)


@FUZZ
@given(data=st.one_of(*(any_bytes(fmt) for fmt in VALID)))
def test_detection_and_reading_raise_only_protocol_errors(data: bytes) -> None:
    try:
        fmt = detect_format(data)
    except ProtocolError:
        return
    read_telemetry_bytes(data, asset="fuzz", fmt=fmt)


@FUZZ
@given(data=st.data())
def test_every_reader_accepts_any_bytes_forced_to_its_format(data: st.DataObject) -> None:
    fmt = data.draw(st.sampled_from(sorted(VALID)))
    payload = data.draw(st.one_of(*(any_bytes(f) for f in VALID)))
    read_telemetry_bytes(payload, asset="fuzz", fmt=fmt)  # type: ignore[arg-type]
