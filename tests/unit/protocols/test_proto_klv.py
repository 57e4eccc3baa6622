"""MISB ST 0601 KLV on bytes: BER, checksum, the fixed mappings, damaged packets, the stream reader."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from shared.contracts.common import AltitudeReference, AngleFrame, GeoPoint, GeoPosition
from shared.protocols.errors import ProtocolError, Severity, Truncated
from shared.protocols.klv import bcc16, ber_length, ber_oid, read_ber_length, read_ber_oid
from shared.protocols.klv_stream import KlvStreamReader
from shared.protocols.klv_telemetry import KlvTelemetryDecoder, local_set_to_telemetry, telemetry_to_local_set
from shared.protocols.st0601 import (
    FULL_RANGE_TAGS,
    MAPPINGS,
    UAS_LS_KEY,
    UasLocalSet,
    build_packet,
    decode_local_set,
    encode_local_set,
)
from tests.unit.protocols.proto_builders import T0_US, klv_stream, sample

# Worked examples of the ST 0601 document: tag -> (value bytes, value).
SPEC_EXAMPLES = {
    5: ("71C2", 159.9744),
    6: ("FD3D", -0.4315),
    7: ("08B8", 3.4059),
    13: ("5595B66D", 60.1768),
    14: ("5B5360C4", 128.4268),
    15: ("C221", 14190.7),
    16: ("CD9C", 144.5713),
    17: ("D917", 152.6436),
    18: ("724A0A20", 160.7192),
    19: ("87F84B86", -168.7923),
    20: ("7DC55ECE", 176.8654),
    21: ("03830926", 68590.98),
    23: ("F101A229", -10.5424),
    24: ("14BC082B", 29.1579),
    25: ("34F3", 3216.0),
}


@pytest.mark.parametrize(("n", "encoded"), [(0, "00"), (127, "7f"), (128, "8180"), (300, "82012c")])
def test_ber_length_short_and_long_forms(n: int, encoded: str) -> None:
    assert ber_length(n).hex() == encoded
    assert read_ber_length(bytes.fromhex(encoded), 0) == (n, len(encoded) // 2)


def test_ber_length_refuses_indefinite_and_cut_short_forms() -> None:
    with pytest.raises(ProtocolError, match="invalid BER length"):
        read_ber_length(b"\x80", 0)
    with pytest.raises(Truncated):
        read_ber_length(b"\x82\x01", 0)


@pytest.mark.parametrize("tag", [1, 65, 127, 128, 143, 16_383, 16_384])
def test_ber_oid_tags_round_trip(tag: int) -> None:
    encoded = ber_oid(tag)
    assert read_ber_oid(encoded, 0, len(encoded)) == (tag, len(encoded))
    assert (len(encoded) == 1) == (tag < 128)


def test_checksum_is_a_sum_of_big_endian_words() -> None:
    assert bcc16(b"\x01\x02\x03") == 0x0102 + 0x0300
    assert bcc16(b"\xff\xff\x00\x02") == 0x0001


@pytest.mark.parametrize("tag", sorted(SPEC_EXAMPLES))
def test_mappings_reproduce_the_standards_examples(tag: int) -> None:
    hex_value, value = SPEC_EXAMPLES[tag]
    mapping = MAPPINGS[tag]
    decoded = mapping.decode(bytes.fromhex(hex_value))
    assert decoded is not None
    assert decoded == pytest.approx(value, abs=max(mapping.resolution, 1e-4) + 0.05 * (tag in (15, 21, 25)))
    assert mapping.encode(decoded).hex().upper() == hex_value


def _full_set() -> UasLocalSet:
    return UasLocalSet(
        precision_time_us=T0_US,
        platform_heading_deg=271.3,
        platform_pitch_deg=-3.2,
        platform_roll_deg=12.5,
        sensor_lat_deg=-33.8688,
        sensor_lon_deg=151.2093,
        sensor_true_alt_m=452.7,
        sensor_hfov_deg=48.2,
        sensor_vfov_deg=27.1,
        sensor_rel_azimuth_deg=310.0,
        sensor_rel_elevation_deg=-55.0,
        sensor_rel_roll_deg=1.5,
        slant_range_m=812.4,
        frame_center_lat_deg=-33.8711,
        frame_center_lon_deg=151.2102,
        frame_center_elevation_m=22.0,
        ls_version=17,
    )


def test_packet_layout_key_time_first_checksum_last() -> None:
    packet = encode_local_set(_full_set())
    assert packet[:16] == UAS_LS_KEY
    length, value_at = read_ber_length(packet, 16)
    assert value_at + length == len(packet)
    assert packet[value_at] == 2 and packet[value_at + 1] == 8
    assert packet[-4:-2] == b"\x01\x02"
    assert int.from_bytes(packet[-2:], "big") == bcc16(packet[:-2])


def test_full_set_round_trips_within_mapping_precision() -> None:
    original = _full_set()
    decoded, end = decode_local_set(encode_local_set(original))
    assert end == len(encode_local_set(original))
    assert decoded.precision_time_us == original.precision_time_us
    assert decoded.ls_version == 17
    for tag, mapping in MAPPINGS.items():
        if tag in FULL_RANGE_TAGS.values():
            continue
        expected = getattr(original, mapping.field)
        assert getattr(decoded, mapping.field) == pytest.approx(expected, abs=mapping.resolution / 2 + 1e-9)


@settings(max_examples=60, deadline=None)
@given(
    lat=st.floats(-90, 90),
    lon=st.floats(-180, 180),
    alt=st.floats(-900, 19_000),
    heading=st.floats(0, 359.99),
    pitch=st.floats(-20, 20),
    roll=st.floats(-50, 50),
    elevation=st.floats(-180, 180),
)
def test_any_in_range_value_round_trips(
    lat: float, lon: float, alt: float, heading: float, pitch: float, roll: float, elevation: float
) -> None:
    ls = UasLocalSet(
        precision_time_us=T0_US,
        platform_heading_deg=heading,
        platform_pitch_deg=pitch,
        platform_roll_deg=roll,
        sensor_lat_deg=lat,
        sensor_lon_deg=lon,
        sensor_true_alt_m=alt,
        sensor_rel_elevation_deg=elevation,
    )
    decoded, _ = decode_local_set(encode_local_set(ls))
    for tag in (5, 6, 7, 13, 14, 15, 19):
        mapping = MAPPINGS[tag]
        expected = getattr(ls, mapping.field)
        got = getattr(decoded, mapping.field)
        if tag == 5:
            assert min(abs(got - expected), 360 - abs(got - expected)) <= mapping.resolution
        else:
            assert got == pytest.approx(expected, abs=mapping.resolution / 2 + 1e-9)


def test_bad_checksum_is_refused_with_its_position() -> None:
    packet = bytearray(encode_local_set(_full_set()))
    packet[30] ^= 0x01
    with pytest.raises(ProtocolError, match="checksum mismatch") as caught:
        decode_local_set(bytes(packet))
    assert caught.value.offset == len(packet) - 2
    assert "byte" in str(caught.value)


def test_truncated_packet_is_refused() -> None:
    packet = encode_local_set(_full_set())
    with pytest.raises(Truncated, match="truncated"):
        decode_local_set(packet[:-5])


def test_packet_without_checksum_is_refused() -> None:
    body = bytes([2, 8]) + T0_US.to_bytes(8, "big")
    with pytest.raises(ProtocolError, match="checksum item"):
        decode_local_set(UAS_LS_KEY + ber_length(len(body)) + body)


def test_wrong_item_size_is_refused() -> None:
    with pytest.raises(ProtocolError, match="tag 13 has 2 bytes"):
        decode_local_set(build_packet([(2, T0_US.to_bytes(8, "big")), (13, b"\x00\x01")]))


def test_error_values_decode_to_none() -> None:
    packet = build_packet(
        [
            (2, T0_US.to_bytes(8, "big")),
            (6, b"\x80\x00"),
            (13, b"\x80\x00\x00\x00"),
            (14, b"\x80\x00\x00\x00"),
            (23, b"\x80\x00\x00\x00"),
        ]
    )
    decoded, _ = decode_local_set(packet)
    assert decoded.platform_pitch_deg is None
    assert decoded.sensor_lat_deg is None and decoded.sensor_lon_deg is None
    assert decoded.frame_center_lat_deg is None
    assert {"platform_pitch_deg", "sensor_lat_deg", "frame_center_lat_deg"} <= decoded.present


def test_steep_pitch_travels_in_the_full_range_tag() -> None:
    ls = UasLocalSet(precision_time_us=T0_US, platform_pitch_deg=-35.0, platform_roll_deg=70.0)
    packet = encode_local_set(ls)
    decoded, _ = decode_local_set(packet)
    assert decoded.platform_pitch_deg == pytest.approx(-35.0, abs=1e-6)
    assert decoded.platform_roll_deg == pytest.approx(70.0, abs=1e-6)
    short_only, _ = decode_local_set(build_packet([(2, T0_US.to_bytes(8, "big")), (6, MAPPINGS[6].encode(-35))]))
    assert short_only.platform_pitch_deg is None


def test_unmapped_tags_are_kept_raw_and_re_encoded() -> None:
    ls = UasLocalSet(precision_time_us=T0_US, other_items=((3, b"MISSION01"), (200, b"\x01\x02")))
    decoded, _ = decode_local_set(encode_local_set(ls))
    assert decoded.other_items == ((3, b"MISSION01"), (200, b"\x01\x02"))


def test_out_of_range_unsigned_value_is_an_encoding_error() -> None:
    with pytest.raises(ValueError, match="outside"):
        encode_local_set(UasLocalSet(precision_time_us=T0_US, sensor_true_alt_m=25_000.0))


def test_stream_reader_resyncs_over_garbage_and_reports_damage() -> None:
    good = klv_stream(3)
    one = len(good) // 3
    broken = bytearray(good[one : 2 * one])
    broken[40] ^= 0xFF
    other_key = bytes.fromhex("060E2B34020B01010E01030102000000")  # another local set: skipped, counted
    data = b"\x00junk" + good[:one] + bytes(broken) + other_key + b"\x02ab" + good[2 * one :] + good[:20]
    reader = KlvStreamReader()
    found = [p for i in range(0, len(data), 7) for p in reader.feed(data[i : i + 7])]
    reader.finish()
    assert len(found) == 2
    assert found[0][0] == 5
    assert reader.other_packets == 1
    messages = [str(p) for p in reader.problems]
    assert messages[0] == "klv: byte 0: skipped 5 bytes that are not KLV"
    assert any("checksum mismatch" in m for m in messages)
    assert "truncated packet at the end" in messages[-1]
    assert len(messages) == 3


def test_decoder_carries_omitted_tags_over_from_earlier_packets() -> None:
    decoder = KlvTelemetryDecoder("uav1")
    full = telemetry_to_local_set(sample(0))
    assert decoder.push(decode_local_set(encode_local_set(full))[0]) is not None
    partial = UasLocalSet(precision_time_us=T0_US + 100_000, sensor_lat_deg=45.5)
    merged = decoder.push(decode_local_set(encode_local_set(partial))[0])
    assert merged is not None
    assert merged.position.lat == pytest.approx(45.5, abs=1e-6)
    assert merged.position.lon == pytest.approx(full.sensor_lon_deg, abs=1e-6)
    assert merged.platform.yaw_deg == pytest.approx(full.platform_heading_deg, abs=0.01)


def test_decoder_refuses_packets_without_time_or_position() -> None:
    decoder = KlvTelemetryDecoder("uav1")
    assert decoder.push(UasLocalSet(platform_heading_deg=1.0, present=frozenset({"platform_heading_deg"}))) is None
    assert decoder.push(UasLocalSet(precision_time_us=T0_US, present=frozenset({"precision_time_us"}))) is None
    assert [p.message for p in decoder.problems] == [
        "packet has no precision time stamp (tag 2)",
        "no sensor position yet (tags 13, 14, 15)",
    ]


def test_conversion_states_its_frames() -> None:
    original = sample(3)
    t, _ = decode_local_set(encode_local_set(telemetry_to_local_set(original)))
    converted = local_set_to_telemetry(t, "uav1")
    assert converted.position.alt_ref is AltitudeReference.MSL
    assert converted.gimbal is not None and converted.gimbal.frame is AngleFrame.PLATFORM
    assert converted.gimbal.yaw_deg == pytest.approx(15.0, abs=1e-5)
    assert converted.gimbal.pitch_deg == pytest.approx(-40.0, abs=1e-5)
    assert converted.sample_time == original.sample_time
    assert converted.position.alt_m == pytest.approx(original.position.alt_m, abs=0.16)
    assert converted.camera is not None and converted.camera.hfov_deg == pytest.approx(62.0, abs=0.003)


def test_only_msl_altitudes_can_be_encoded() -> None:
    with pytest.raises(ValueError, match="MSL"):
        telemetry_to_local_set(sample(0, alt_ref=AltitudeReference.ELLIPSOID))


def test_where_the_sensor_looks_reaches_the_contract() -> None:
    centre = GeoPosition(lat=45.0712, lon=7.6843, alt_m=241.5, alt_ref=AltitudeReference.MSL)
    corners = [GeoPoint(lat=45.0712 + dlat, lon=7.6843 + dlon) for dlat, dlon in CORNER_OFFSETS]
    original = sample(0).model_copy(
        update={"frame_center": centre, "frame_corners": corners, "slant_range_m": 812.4, "target_width_m": 305.2}
    )
    ls = telemetry_to_local_set(original)
    packet = encode_local_set(ls)
    decoded, _ = decode_local_set(packet)
    assert decoded.corner_lat1_deg is not None and decoded.offset_corner_lat1_deg is not None  # 82-89 and 26-33
    got = local_set_to_telemetry(decoded, "uav1")
    assert got.frame_center is not None and got.frame_center.alt_ref is AltitudeReference.MSL
    assert (got.frame_center.lat, got.frame_center.lon) == pytest.approx((45.0712, 7.6843), abs=1e-7)
    assert got.frame_center.alt_m == pytest.approx(241.5, abs=0.2)
    assert got.slant_range_m == pytest.approx(812.4, abs=0.01)
    assert got.target_width_m == pytest.approx(305.2, abs=0.1)
    assert got.frame_corners is not None
    for want, have in zip(corners, got.frame_corners, strict=True):
        assert (have.lat, have.lon) == pytest.approx((want.lat, want.lon), abs=1e-7)


def test_corner_offsets_alone_are_added_to_the_frame_centre() -> None:
    items = [(2, T0_US.to_bytes(8, "big")), (23, MAPPINGS[23].encode(-10.5424)), (24, MAPPINGS[24].encode(29.1579))]
    for i, (dlat, dlon) in enumerate(CORNER_OFFSETS):
        items += [(26 + 2 * i, MAPPINGS[26 + 2 * i].encode(dlat)), (27 + 2 * i, MAPPINGS[27 + 2 * i].encode(dlon))]
    decoded, _ = decode_local_set(build_packet(items))
    corners = decoded.corners()
    assert corners is not None
    resolution = MAPPINGS[26].resolution
    assert resolution == pytest.approx(0.075 / 32767)
    for (lat, lon), (dlat, dlon) in zip(corners, CORNER_OFFSETS, strict=True):
        assert lat == pytest.approx(-10.5424 + dlat, abs=resolution + 1e-7)
        assert lon == pytest.approx(29.1579 + dlon, abs=resolution + 1e-7)
    without_centre, _ = decode_local_set(build_packet([items[0], *items[3:]]))
    assert without_centre.corners() is None


def test_far_corners_travel_only_in_the_full_precision_tags() -> None:
    centre = GeoPosition(lat=45.0, lon=7.0, alt_m=200.0, alt_ref=AltitudeReference.MSL)
    corners = [GeoPoint(lat=45.2, lon=6.8), GeoPoint(lat=45.2, lon=7.2), GeoPoint(lat=45.0, lon=7.1), centre_point()]
    ls = telemetry_to_local_set(sample(0).model_copy(update={"frame_center": centre, "frame_corners": corners}))
    assert ls.offset_corner_lat1_deg is None and ls.corner_lat1_deg == 45.2
    got = local_set_to_telemetry(decode_local_set(encode_local_set(ls))[0], "uav1")
    assert got.frame_corners is not None and got.frame_corners[0].lat == pytest.approx(45.2, abs=1e-7)


def test_packet_without_platform_attitude_is_a_sample_with_attitude_unknown() -> None:
    ls = UasLocalSet(precision_time_us=T0_US, sensor_lat_deg=45.0, sensor_lon_deg=7.0, sensor_true_alt_m=300.0)
    decoder = KlvTelemetryDecoder("uav1")
    got = decoder.push(decode_local_set(encode_local_set(ls))[0])
    assert got is not None and got.platform is None
    assert got.position.alt_m == pytest.approx(300.0, abs=0.2)
    assert decoder.problems == []


def test_missing_position_is_a_note_and_a_missing_time_is_damage() -> None:
    decoder = KlvTelemetryDecoder("uav1")
    decoder.push(UasLocalSet(platform_heading_deg=1.0, present=frozenset({"platform_heading_deg"})))
    decoder.push(UasLocalSet(precision_time_us=T0_US, present=frozenset({"precision_time_us"})))
    assert [p.severity for p in decoder.problems] == [Severity.DAMAGE, Severity.NOTE]


CORNER_OFFSETS = [(0.0021, -0.0032), (0.0024, 0.0029), (-0.0018, 0.0027), (-0.0016, -0.0025)]


def centre_point() -> GeoPoint:
    return GeoPoint(lat=45.0, lon=6.9)
