"""KLV carried in MPEG-TS: PAT/PMT, both carriages, PTS, PES spanning packets, damaged streams."""

from __future__ import annotations

import pytest

from shared.protocols.klv_telemetry import telemetry_to_local_set
from shared.protocols.mpegts import TS_PACKET, TsKlvDemuxer, crc32_mpeg2
from shared.protocols.mpegts_mux import TsKlvMuxer
from shared.protocols.reader import read_telemetry_bytes
from shared.protocols.st0601 import UasLocalSet, decode_local_set, encode_local_set
from tests.unit.protocols.proto_builders import T0_US, sample


def _packets(count: int) -> list[bytes]:
    return [encode_local_set(telemetry_to_local_set(sample(i))) for i in range(count)]


def _demux(data: bytes, chunk: int = 1000) -> tuple[list, TsKlvDemuxer]:
    demuxer = TsKlvDemuxer()
    units = [u for i in range(0, len(data), chunk) for u in demuxer.feed(data[i : i + chunk])]
    return units + demuxer.finish(), demuxer


def test_crc32_mpeg2_check_value() -> None:
    assert crc32_mpeg2(b"123456789") == 0x0376E6E7


@pytest.mark.parametrize(("synchronous", "stream_type"), [(True, 0x15), (False, 0x06)])
def test_klv_round_trips_through_the_transport_stream(synchronous: bool, stream_type: int) -> None:
    packets = _packets(5)
    ts = TsKlvMuxer(synchronous=synchronous).mux([(9000 * i, p) for i, p in enumerate(packets)])
    assert len(ts) % TS_PACKET == 0
    assert all(ts[i] == 0x47 for i in range(0, len(ts), TS_PACKET))
    units, demuxer = _demux(ts)
    assert demuxer.klv_pids == {0x101: stream_type}
    assert [u.data for u in units] == packets
    assert [u.pts for u in units] == [9000 * i for i in range(5)]
    assert demuxer.problems == []


def test_a_packet_larger_than_one_ts_packet_is_reassembled() -> None:
    big = encode_local_set(UasLocalSet(precision_time_us=T0_US, other_items=((3, b"x" * 900),)))
    units, demuxer = _demux(TsKlvMuxer().mux([(None, big), (None, big)]), chunk=61)
    assert [u.data for u in units] == [big, big]
    assert units[0].pts is None
    assert demuxer.problems == []


def test_m2ts_192_byte_packets_are_read() -> None:
    ts = TsKlvMuxer().mux([(0, p) for p in _packets(3)])
    m2ts = b"".join(b"\x00\x00\x00\x00" + ts[i : i + TS_PACKET] for i in range(0, len(ts), TS_PACKET))
    units, demuxer = _demux(m2ts)
    assert len(units) == 3 and demuxer.problems == []


def test_lost_packet_and_garbage_are_reported_and_the_rest_read() -> None:
    big = encode_local_set(UasLocalSet(precision_time_us=T0_US, other_items=((3, b"y" * 400),)))
    ts = TsKlvMuxer(tables_every=100).mux([(0, big)] * 4)
    # Tables take 2 packets; each PES takes 3. Drop the 2nd packet of the 2nd PES, add garbage.
    lost = 2 + 3 + 1
    damaged = ts[: lost * TS_PACKET] + b"\x13\x37garbage" + ts[(lost + 1) * TS_PACKET :]
    units, demuxer = _demux(damaged)
    assert len(units) == 3
    messages = [p.message for p in demuxer.problems]
    assert any(m.startswith("lost TS sync; skipped 9 bytes") for m in messages)
    assert any(m.startswith("continuity error on PID 257") for m in messages)
    assert demuxer.problems[0].offset == lost * TS_PACKET


def test_pmt_with_bad_crc_is_ignored_so_no_klv_stream_is_found() -> None:
    ts = bytearray(TsKlvMuxer(tables_every=100).mux([(0, p) for p in _packets(2)]))
    ts[2 * TS_PACKET - 6] ^= 0xFF  # inside the PMT section, which ends its packet
    units, demuxer = _demux(bytes(ts))
    assert units == []
    assert any("fails its CRC" in p.message for p in demuxer.problems)


def test_truncated_stream_reports_the_cut_pes() -> None:
    big = encode_local_set(UasLocalSet(precision_time_us=T0_US, other_items=((3, b"z" * 400),)))
    ts = TsKlvMuxer().mux([(0, big)])
    units, demuxer = _demux(ts[: 3 * TS_PACKET + 50])
    assert units == []
    messages = [p.message for p in demuxer.problems]
    assert "50 trailing bytes do not make a whole TS packet" in messages
    assert any("cut short" in m for m in messages)


def test_reading_ts_bytes_gives_samples() -> None:
    ts = TsKlvMuxer().mux([(9000 * i, p) for i, p in enumerate(_packets(4))])
    samples, problems = read_telemetry_bytes(ts, asset="uav1")
    assert problems == []
    assert [s.sample_time for s in samples] == [sample(i).sample_time for i in range(4)]
    first, _ = decode_local_set(_packets(1)[0])
    assert samples[0].position.lat == pytest.approx(first.sensor_lat_deg)
