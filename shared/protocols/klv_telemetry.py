"""MISB ST 0601 packets to and from normalized telemetry (sensor position MSL, gimbal relative to platform).

Where the sensor says it looks travels with each sample: frame centre (tags 23-25, or 78 above the
ellipsoid), the four corners (full positions 82-89 preferred, else frame centre plus offsets 26-33), slant
range (21) and target width (22). A packet without platform attitude gives a sample with it unknown.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import fields as dataclass_fields
from dataclasses import replace
from typing import Any

from pydantic import ValidationError

from shared.contracts.common import AltitudeReference, AngleFrame, GeoPosition
from shared.contracts.telemetry import Telemetry, TelemetrySource
from shared.protocols.errors import Incomplete, Problem, ProtocolError
from shared.protocols.rotations import gimbal_in_platform, wrap_deg
from shared.protocols.sample import from_unix_us, sample_id, to_unix_us, validation_detail
from shared.protocols.st0601 import LS_VERSION, MAPPINGS, UasLocalSet, corners_of

OFFSET_LIMIT_DEG = MAPPINGS[26].hi
"""Corner offsets (tags 26-33) reach this far from the frame centre; farther corners need tags 82-89."""

logger = logging.getLogger(__name__)


def _fov(value: float | None) -> float | None:
    return value if value is not None and 0.0 < value < 180.0 else None


def _position(lat: float | None, lon: float | None, msl: float | None, hae: float | None) -> dict[str, Any] | None:
    if lat is None or lon is None:
        return None
    if msl is not None:
        return {"lat": lat, "lon": lon, "alt_m": msl, "alt_ref": AltitudeReference.MSL}
    if hae is not None:
        return {"lat": lat, "lon": lon, "alt_m": hae, "alt_ref": AltitudeReference.ELLIPSOID}
    return None


def local_set_fields(ls: UasLocalSet, asset: str, *, offset: int | None = None) -> dict[str, Any]:
    """The sample fields of a (merged) local set, for the contract to validate.

    Raises ProtocolError without a time stamp and Incomplete without a sensor position.
    """
    return values_fields({f.name: getattr(ls, f.name) for f in dataclass_fields(ls)}, asset, offset=offset)


def values_fields(values: Mapping[str, Any], asset: str, *, offset: int | None = None) -> dict[str, Any]:
    """:func:`local_set_fields` of local-set values by field name (absent ones missing or None)."""
    get = values.get
    time_us = get("precision_time_us")
    if time_us is None:
        raise ProtocolError("packet has no precision time stamp (tag 2)", offset=offset, fmt="klv")
    position = _position(
        get("sensor_lat_deg"), get("sensor_lon_deg"), get("sensor_true_alt_m"), get("sensor_ellipsoid_height_m")
    )
    if position is None:
        raise Incomplete("no sensor position yet (tags 13, 14, 15)", offset=offset, fmt="klv")
    sample_time = from_unix_us(time_us, fmt="klv", offset=offset)
    fields: dict[str, Any] = {
        "id": sample_id(asset, TelemetrySource.KLV, sample_time),
        "asset": asset,
        "sample_time": sample_time,
        "source": TelemetrySource.KLV,
        "position": position,
        "slant_range_m": get("slant_range_m"),
        "target_width_m": get("target_width_m"),
        "frame_center": _position(
            get("frame_center_lat_deg"),
            get("frame_center_lon_deg"),
            get("frame_center_elevation_m"),
            get("frame_center_hae_m"),
        ),
    }
    heading, pitch, roll = get("platform_heading_deg"), get("platform_pitch_deg"), get("platform_roll_deg")
    if heading is not None and pitch is not None and roll is not None:
        fields["platform"] = {"yaw_deg": heading % 360.0, "pitch_deg": pitch, "roll_deg": roll}
    azimuth, elevation = get("sensor_rel_azimuth_deg"), get("sensor_rel_elevation_deg")
    if azimuth is not None and elevation is not None:
        fields["gimbal"] = {
            "yaw_deg": wrap_deg(azimuth),
            "pitch_deg": elevation,
            "roll_deg": wrap_deg(get("sensor_rel_roll_deg") or 0.0),
            "frame": AngleFrame.PLATFORM,
        }
    hfov, vfov = _fov(get("sensor_hfov_deg")), _fov(get("sensor_vfov_deg"))
    if hfov is not None or vfov is not None:
        fields["camera"] = {"hfov_deg": hfov, "vfov_deg": vfov}
    corners = corners_of(values)
    if corners is not None:
        fields["frame_corners"] = [{"lat": lat, "lon": lon} for lat, lon in corners]
    return fields


def local_set_to_telemetry(ls: UasLocalSet, asset: str, *, offset: int | None = None) -> Telemetry:
    """One sample from a (merged) local set; raises ProtocolError when time or position lack or are invalid."""
    fields = local_set_fields(ls, asset, offset=offset)
    try:
        return Telemetry.model_validate(fields)
    except ValidationError as exc:
        raise ProtocolError(f"values out of range: {validation_detail(exc)}", offset=offset, fmt="klv") from exc


class KlvTelemetryDecoder:
    """Successive packets to samples; a packet's omitted tags keep the values of earlier packets."""

    def __init__(self, asset: str) -> None:
        self.asset = asset
        self._values: dict[str, Any] = {}
        self.problems: list[Problem] = []

    def fields(self, ls: UasLocalSet, *, offset: int | None = None) -> dict[str, Any] | None:
        """The sample fields this packet completes (for validation in bulk), or None with a problem recorded."""
        return self.fields_of_values(ls.values(), offset=offset)

    def fields_of_values(self, carried: dict[str, Any], *, offset: int | None = None) -> dict[str, Any] | None:
        """:meth:`fields` of a packet's values by field name (``decode_values``)."""
        self._values.update(carried)
        try:
            if carried.get("precision_time_us") is None:
                raise ProtocolError("packet has no precision time stamp (tag 2)", offset=offset, fmt="klv")
            return values_fields(self._values, self.asset, offset=offset)
        except ProtocolError as exc:
            self.problems.append(exc.to_problem())
            return None

    def push(self, ls: UasLocalSet, *, offset: int | None = None) -> Telemetry | None:
        """The sample this packet completes, or None (with a problem recorded) when it cannot."""
        fields = self.fields(ls, offset=offset)
        if fields is None:
            return None
        try:
            return Telemetry.model_validate(fields)
        except ValidationError as exc:
            self.problems.append(Problem(f"values out of range: {validation_detail(exc)}", offset=offset, fmt="klv"))
            return None


def _corner_items(sample: Telemetry) -> dict[str, Any]:
    """Tags 82-89 of the reported corners, and 26-33 as well where they fit (older receivers read only those)."""
    corners, centre = sample.frame_corners, sample.frame_center
    if corners is None:
        return {}
    items = {}
    for i, corner in enumerate(corners, 1):
        items[f"corner_lat{i}_deg"], items[f"corner_lon{i}_deg"] = corner.lat, corner.lon
    if centre is not None:
        offsets = {}
        for i, corner in enumerate(corners, 1):
            offsets[f"offset_corner_lat{i}_deg"] = corner.lat - centre.lat
            offsets[f"offset_corner_lon{i}_deg"] = wrap_deg(corner.lon - centre.lon)
        if all(abs(v) < OFFSET_LIMIT_DEG for v in offsets.values()):
            items.update(offsets)
    return items


def telemetry_to_local_set(
    sample: Telemetry,
    *,
    slant_range_m: float | None = None,
    frame_center: GeoPosition | None = None,
) -> UasLocalSet:
    """The ST 0601 content of a sample (for the simulator), with what it reports about where the sensor looks.

    ``slant_range_m`` and ``frame_center``, where given, replace the sample's own. The altitudes (position,
    frame centre) must be MSL.
    """
    if slant_range_m is not None or frame_center is not None:
        update: dict[str, object] = {}
        if slant_range_m is not None:
            update["slant_range_m"] = slant_range_m
        if frame_center is not None:
            update["frame_center"] = frame_center
        sample = sample.model_copy(update=update)
    frame_center = sample.frame_center
    for pos in (sample.position, frame_center):
        if pos is not None and pos.alt_ref is not AltitudeReference.MSL:
            raise ValueError(f"ST 0601 altitudes are MSL; got an altitude above {pos.alt_ref.value}")
    platform = sample.platform
    # ST 0601 sensor angles are relative to the platform: without its attitude they cannot be written.
    gimbal = None if sample.gimbal is None or platform is None else gimbal_in_platform(platform, sample.gimbal)
    camera = sample.camera
    base = UasLocalSet(
        precision_time_us=to_unix_us(sample.sample_time),
        platform_heading_deg=None if platform is None else platform.yaw_deg,
        platform_pitch_deg=None if platform is None else platform.pitch_deg,
        platform_roll_deg=None if platform is None else platform.roll_deg,
        sensor_lat_deg=sample.position.lat,
        sensor_lon_deg=sample.position.lon,
        sensor_true_alt_m=sample.position.alt_m,
        sensor_hfov_deg=None if camera is None else camera.hfov_deg,
        sensor_vfov_deg=None if camera is None else camera.vfov_deg,
        sensor_rel_azimuth_deg=None if gimbal is None else gimbal.yaw_deg,
        sensor_rel_elevation_deg=None if gimbal is None else gimbal.pitch_deg,
        sensor_rel_roll_deg=None if gimbal is None else gimbal.roll_deg,
        slant_range_m=sample.slant_range_m,
        target_width_m=sample.target_width_m,
        frame_center_lat_deg=None if frame_center is None else frame_center.lat,
        frame_center_lon_deg=None if frame_center is None else frame_center.lon,
        frame_center_elevation_m=None if frame_center is None else frame_center.alt_m,
        ls_version=LS_VERSION,
    )
    return replace(base, **_corner_items(sample))
