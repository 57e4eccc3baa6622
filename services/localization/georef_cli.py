"""``inus georef FILE``: the platform's ground point of each sample's image centre and corners, beside the sensor's own.

For every sample of a telemetry file (any format ``inus telemetry`` reads), the image centre, the four
corners and each ``--pixel U,V`` are ray-cast to the ground by the localization service's code, with the
localization settings of ``--asset``/``--camera`` (``INUS_LOCALIZATION_*``, as the service reads them) and
what the options override. Where the file reports a frame centre and corners (MISB ST 0601), their
distance to the platform's points is printed, in metres and as a share of the slant range, and a summary
(median, 95th percentile, maximum) ends the output. ``--json``: one JSON object per sample, then
``{"summary": ...}``.

Exit status: 0 when samples were georeferenced; 1 when the file had damage, or the median centre distance
exceeds ``--fail-above`` percent of the slant range; 2 when nothing could be read or georeferenced.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import Any, TextIO

from pydantic import ValidationError

from services.localization.config import CameraSettings, EllipsoidGround, GridGround, LocalizationSettings
from services.localization.georef import CORNER_NAMES, Georeferencer, GeorefSetup, SampleGeoref, summarise
from shared.protocols.file_cli import add_file_arguments, read_file_or_say

logger = logging.getLogger(__name__)

EXIT_OK, EXIT_FAILED, EXIT_UNREADABLE = 0, 1, 2
DEFAULT_CAMERA = "georef"


def _pixel(text: str) -> tuple[float, float]:
    u, sep, v = text.partition(",")
    try:
        if not sep:
            raise ValueError
        return float(u), float(v)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a pixel is U,V (e.g. 960,540), not {text!r}") from None


def _size(text: str) -> tuple[int, int]:
    w, sep, h = text.lower().partition("x")
    if not sep or not w.isdigit() or not h.isdigit() or int(w) < 1 or int(h) < 1:
        raise argparse.ArgumentTypeError(f"the image size is WIDTHxHEIGHT (e.g. 1920x1080), not {text!r}")
    return int(w), int(h)


def build_parser() -> argparse.ArgumentParser:
    """Arguments of ``inus georef``."""
    parser = argparse.ArgumentParser(prog="inus georef", description=__doc__.splitlines()[0])
    add_file_arguments(parser, "telemetry file (ST 0601 KLV or MPEG-TS, tlog, SRT, ...)")
    parser.add_argument("--pixel", type=_pixel, action="append", default=[], help="also this pixel U,V (repeatable)")
    parser.add_argument("--json", action="store_true", help="JSON lines instead of text")
    parser.add_argument(
        "--ground",
        default=None,
        help="'reported': level ground at each sample's reported frame-centre elevation; or a height above the "
        "WGS84 ellipsoid (m); default: the localization settings' ground",
    )
    parser.add_argument("--dem", type=Path, help="height grid (.npz, ellipsoidal heights) as the ground")
    parser.add_argument("--size", type=_size, help="image size WIDTHxHEIGHT (default: 1920 wide, aspect from the FOV)")
    parser.add_argument("--hfov", type=float, help="horizontal field of view (deg) when the file reports none")
    parser.add_argument("--calibration", type=Path, help="camera calibration file (inus calibrate)")
    parser.add_argument(
        "--geoid-undulation",
        type=float,
        help="geoid height N (m) for MSL altitudes (default: the settings', else 0 when the ground is reported "
        "in MSL too, where it cancels)",
    )
    parser.add_argument("--camera", default=DEFAULT_CAMERA, help="camera name in the localization settings")
    parser.add_argument("--every", type=int, default=1, help="georeference one sample in N (default: all)")
    parser.add_argument(
        "--fail-above", type=float, help="exit 1 when the median centre distance exceeds this %% of the slant range"
    )
    return parser


def _settings(args: argparse.Namespace, asset: str) -> LocalizationSettings:
    base = LocalizationSettings()
    key = f"{asset}/{args.camera}"
    camera = base.cameras.get(key, CameraSettings())
    overrides: dict[str, Any] = {}
    if args.hfov is not None:
        overrides["hfov_deg"] = args.hfov
    if args.calibration is not None:
        overrides["calibration_file"] = args.calibration
    if args.dem is not None:
        overrides["ground"] = GridGround(kind="grid", path=args.dem)
    elif args.ground not in (None, "reported"):
        overrides["ground"] = EllipsoidGround(kind="ellipsoid", height_m=float(args.ground))
    updates: dict[str, Any] = {"cameras": {**base.cameras, key: camera.model_copy(update=overrides)}}
    if args.geoid_undulation is not None:
        updates["geoid_undulation_m"] = args.geoid_undulation
    elif base.geoid_undulation_m is None and args.ground == "reported":
        updates["geoid_undulation_m"] = 0.0
    return base.model_copy(update=updates)


def _text(result: SampleGeoref) -> str:
    if result.refused is not None:
        return f"{result.sample_time}  not georeferenced: {result.refused}"
    parts = [result.sample_time]
    c = result.centre
    if c is not None and c.platform is not None:
        parts.append(f"centre {c.platform.lat:.7f} {c.platform.lon:.7f} {c.platform.h:.1f} m")
        if c.reported is not None and c.distance_m is not None:
            share = result.centre_fraction
            extra = f", {100 * share:.3f}% of {result.slant_range_m:.1f} m" if share is not None else ""
            parts.append(f"reported {c.reported.lat:.7f} {c.reported.lon:.7f}: {c.distance_m:.2f} m{extra}")
    elif c is not None:
        parts.append("centre: the ray misses the ground")
    corners = [f"{n} {k.distance_m:.2f}" for n, k in zip(CORNER_NAMES, result.corners, strict=False) if k.distance_m]
    if corners:
        parts.append("corners (m) " + " ".join(corners))
    for (u, v), g in result.pixels:
        parts.append(f"pixel {u:g},{v:g} " + ("misses the ground" if g is None else f"{g.lat:.7f} {g.lon:.7f}"))
    return "  ".join(parts)


def _summary_text(summary: dict[str, Any]) -> list[str]:
    lines = [f"{summary['georeferenced']} of {summary['samples']} samples georeferenced"]
    for reason, count in summary["refused"].items():
        lines.append(f"  {count} not georeferenced: {reason}")
    labels = {
        "centre_distance_m": ("centre distance", "m", 1.0),
        "centre_fraction_of_slant_range": ("centre distance / slant range", "%", 100.0),
        "corner_distance_m": ("corner distance", "m", 1.0),
        "corner_fraction_of_slant_range": ("corner distance / slant range", "%", 100.0),
        "sensor_self_consistency_m": ("sensor self-consistency |slant - range to its centre|", "m", 1.0),
    }
    for key, (label, unit, scale) in labels.items():
        stats = summary.get(key)
        if stats:
            values = ", ".join(f"{name} {scale * value:.3f} {unit}" for name, value in stats.items())
            lines.append(f"{label}: {values}")
    return lines


def run(argv: list[str] | None, out: TextIO, err: TextIO) -> int:
    """Georeference the file's samples; returns the exit status."""
    args = build_parser().parse_args(argv)
    path: Path = args.file
    read = read_file_or_say(args, "inus georef", err)
    if read is None:
        return EXIT_UNREADABLE
    samples, problems = read
    if not samples:
        print(f"inus georef: {path}: no readable telemetry sample", file=err)
        return EXIT_UNREADABLE
    try:
        settings = _settings(args, samples[0].asset)
    except (ValidationError, ValueError) as exc:
        print(f"inus georef: invalid settings: {exc}", file=err)
        return EXIT_UNREADABLE
    size = args.size or (None, None)
    setup = GeorefSetup(
        settings=settings,
        camera=args.camera,
        width=size[0],
        height=size[1],
        pixels=tuple(args.pixel),
        ground="reported" if args.ground == "reported" else "configured",
    )
    georef = Georeferencer(setup)
    results = [georef.sample(i, s) for i, s in enumerate(samples[:: max(1, args.every)])]
    summary = summarise(results)
    for result in results:
        out.write((json.dumps(result.as_dict()) if args.json else _text(result)) + "\n")
    if args.json:
        out.write(json.dumps({"summary": summary}) + "\n")
    else:
        out.write("\n".join(_summary_text(summary)) + "\n")
    damaged = [p for p in problems if p.is_damage]
    for problem in damaged:
        print(f"inus georef: {path}: damage: {problem}", file=err)
    if not summary["georeferenced"]:
        return EXIT_UNREADABLE
    median = (summary["centre_fraction_of_slant_range"] or {}).get("median")
    if args.fail_above is not None and median is not None and 100 * median > args.fail_above:
        print(f"inus georef: median centre distance {100 * median:.3f}% > {args.fail_above}%", file=err)
        return EXIT_FAILED
    return EXIT_FAILED if damaged else EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``inus georef``."""
    return run(argv, sys.stdout, sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
