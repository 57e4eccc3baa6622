"""The one table of what each bench's figures mean: direction (higher or lower is better), goal, judged or not.

Per run (a bench's name, or a variant's from ``runs.VARIANTS``) the figures are dotted paths into its JSON
(``fnmatch`` wildcards allowed, the first match wins); ``shown`` names the keys that are sizes, settings,
descriptions or the bare engine's own rates: shown beside the baseline, never flagged. A figure with no
direction, a bench missing from the table and a key it does not declare are shown the same way. *Judged*
figures are ratios of two sides measured in the same run, which a shared machine disturbs far less than
absolute rates: the goals are judged on them. Every key a bench declares (its ``KEYS``) must be covered here
(``tests/unit/bench/test_bench_results.py``), so a new key is given a direction or marked shown on purpose.
"""

from __future__ import annotations

import operator
from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum
from fnmatch import fnmatchcase


class Better(StrEnum):
    """Which way a figure improves."""

    HIGHER = "higher"
    LOWER = "lower"


_OPS: dict[str, Callable[[float, float], bool]] = {
    ">=": operator.ge,
    ">": operator.gt,
    "<=": operator.le,
    "<": operator.lt,
    "==": operator.eq,
}
_SIGNS = {">=": "≥", ">": ">", "<=": "≤", "<": "<", "==": "="}


@dataclass(frozen=True)
class Goal:
    """A figure's goal: ``value op bound`` (``op`` one of ``>= > <= < ==``), or within ``[bound, high]``."""

    op: str
    bound: float
    high: float | None = None

    def met(self, value: float) -> bool:
        """Whether ``value`` reaches the goal."""
        if self.op == "within":
            return self.bound <= value <= (self.high if self.high is not None else self.bound)
        return _OPS[self.op](value, self.bound)

    def __str__(self) -> str:
        if self.op == "within":
            return f"{_number(self.bound)}–{_number(self.high if self.high is not None else self.bound)}"
        return f"{_SIGNS[self.op]} {_number(self.bound)}"


def _number(value: float) -> str:
    return f"{value:,.0f}" if abs(value) >= 10_000 else f"{value:g}"


@dataclass(frozen=True)
class Figure:
    """One figure (or a wildcard family of them) of a bench's JSON."""

    path: str
    better: Better | None
    goal: Goal | None = None
    judged: bool = False
    what: str = ""


@dataclass(frozen=True)
class BenchFigures:
    """A run's figures and the keys it prints that are not judged figures."""

    title: str
    figures: tuple[Figure, ...]
    shown: tuple[str, ...] = ()


def up(path: str, goal: Goal | None = None, *, judged: bool = False, what: str = "") -> Figure:
    """A figure that is better higher."""
    return Figure(path, Better.HIGHER, goal, judged, what)


def down(path: str, goal: Goal | None = None, *, judged: bool = False, what: str = "") -> Figure:
    """A figure that is better lower."""
    return Figure(path, Better.LOWER, goal, judged, what)


def at_least(bound: float) -> Goal:
    return Goal(">=", bound)


def below(bound: float) -> Goal:
    return Goal("<", bound)


def at_most(bound: float) -> Goal:
    return Goal("<=", bound)


NONE = Goal("==", 0)
ALWAYS_SHOWN = ("quick",)
"""Keys every bench prints that are not figures."""

_DETECTION_SHOWN = (
    "model",
    "input",
    "frame",
    "threads",
    "bare_fps",
    "frames_published",
    "detections_received",
    "sliced_tiles",
    "slicing",
    "load_average",
    "bare_side",
    "service_side",
)

FIGURES: dict[str, BenchFigures] = {
    "backend": BenchFigures(
        "back end ingest (MQTT QoS 1 → store) vs a raw pipeline doing the same writes",
        (
            up("ingest_ratio", at_least(0.80), judged=True, what="live ingest over the raw pipeline"),
            up("ingest_drain_ratio", judged=True, what="draining ingest over the raw pipeline"),
            up("ingest_events_per_s", at_least(5000), what="fixes stored per second, live"),
            up("ingest_drain_events_per_s", what="fixes stored per second, draining"),
            down("rest_p95_ms", below(50), what="REST query p95 on the stored events"),
            down("rest_p50_ms"),
            down("ingest_lost", NONE, what="fixes and object events lost by ingest"),
            down("ingest_lost_by_kind.*"),
            down("raw_lost", NONE, what="lost by the raw pipeline"),
        ),
        (
            "raw_pipeline_per_s",
            "raw_pipeline_before_after_per_s",
            "object_events_per_run",
            "events_per_run",
            "store_events",
            "rest_requests",
            "database",
            "http_server",
            "ingest_side",
            "raw_side",
        ),
    ),
    "bus": BenchFigures(
        "bus vs raw paho, 1 KiB QoS 1, both with TCP_NODELAY",
        (
            up("throughput_ratio", at_least(0.90), judged=True, what="bus msg/s over raw paho's (median of rounds)"),
            up("cpu_ratio", judged=True, what="paho's CPU per message over the bus's"),
            down("added_p99_ms", below(1), what="bus p99 latency minus paho's"),
            down("lost", NONE, what="bus messages lost"),
            down("paho_lost", NONE, what="raw paho messages lost"),
            up("bus_msgs_per_s"),
            down("bus_cpu_us_per_msg"),
            down("bus_p50_ms"),
            down("bus_p99_ms"),
            down("bus_lost"),
        ),
        (
            "payload_bytes",
            "messages",
            "latency_probes",
            "paho_msgs_per_s",
            "round_ratios",
            "rounds",
            "paho_cpu_us_per_msg",
            "paho_p50_ms",
            "paho_p99_ms",
            "bus_side",
            "paho_side",
        ),
    ),
    "detection": BenchFigures(
        "detection service vs bare session.run, thermal model",
        (
            up("ratio", at_least(0.85), judged=True, what="service frames/s over bare inference's"),
            up("detector_ratio", judged=True, what="the detector's detect() over bare inference"),
            up("service_fps"),
            up("detector_fps"),
            up("sliced_fps_3840x2160", at_least(2), what="sliced inference, RGB model, 3840×2160"),
        ),
        _DETECTION_SHOWN,
    ),
    "detection_rgb": BenchFigures(
        "detection service vs bare session.run, RGB model (1280×720 simulated frames)",
        (
            up("ratio", at_least(0.85), judged=True, what="service frames/s over bare inference's"),
            up("detector_ratio", judged=True, what="the detector's detect() over bare inference"),
            up("service_fps", at_least(25), what="service frames/s"),
            up("detector_fps"),
            up("sliced_fps_3840x2160"),
        ),
        _DETECTION_SHOWN,
    ),
    "e2e": BenchFigures(
        "workstation on the demo stack: capture → event list, first video frame",
        (
            down("capture_to_browser_p95_ms", below(300), what="capture → event list row, p95"),
            down("video_first_frame_ms", below(2000), what="login → first video frame"),
            down("capture_to_browser_p50_ms"),
            down("capture_to_map_p50_ms"),
            down("capture_to_map_p95_ms"),
            down("capture_to_box_p50_ms"),
            down("capture_to_box_p95_ms"),
            down("stack_ready_s"),
        ),
        (
            "camera",
            "seconds",
            "video_frames",
            "fixes_stored",
            "fixes_rendered",
            "map_fixes_rendered",
            "box_frames_rendered",
            "goal_p95_ms",
            "goal_first_frame_ms",
        ),
    ),
    "events": BenchFigures(
        "event pipeline: detections absorbed into object events, alert latency",
        (
            up("detections_per_s", at_least(2000), what="fixes stored and absorbed by the lifecycle per second"),
            down("alert_latency_p95_ms", below(500), what="fix → alert on the live stream, p95"),
            up("lifecycle_ratio", judged=True, what="with the lifecycle over without it"),
            up("engine_detections_per_s", what="the lifecycle alone, in process"),
            up("ingest_only_detections_per_s"),
            down("alert_latency_p50_ms"),
        ),
        ("object_events", "detections", "objects", "alerts", "database", "http_server"),
    ),
    "georef": BenchFigures(
        "inus georef on simulated ST 0601 streams",
        (
            down("consistent_dem_centre_median_pct", below(1), what="frame centre error, % of slant range"),
            down("consistent_reported_centre_median_pct"),
        ),
        ("*_samples", "*_pct", "*_georeferenced", "*_self_consistency_median_m", "goal_consistent_centre_median_pct"),
    ),
    "ingest": BenchFigures(
        "ingest: decode + align + publish, viewers, glass to glass",
        (
            up("decode_publish_fps_1280x720", at_least(30), what="frames per CPU s, one core"),
            down("extra_viewer_cpu_ratio", below(0.15), judged=True, what="CPU of one more WebRTC viewer"),
            down("glass_to_glass_p50_ms", below(200), what="capture → headless Chromium, p50"),
        ),
        ("decode_publish", "viewers", "glass_to_glass", "live", "cpus"),
    ),
    "localization": BenchFigures(
        "localization: fixes per second, latency, accuracy on the simulated world",
        (
            up("fixes_per_s", at_least(1_000_000), what="pixels to ground fixes on flat ground"),
            up("fixes_per_s_median"),
            up("fixes_with_uncertainty_per_s"),
            up("dem_fixes_per_s"),
            down("event_latency_ms", what="one event through the broker, p50"),
            down("event_latency_p90_ms"),
            down("sim_round_trip_max_error_m", at_most(0.01), what="noiseless round trip, max"),
            down("sim_noise_median_error_m", at_most(3), what="with GNSS, attitude and pixel noise, median"),
            Figure("sim_noise_ce90_coverage", None, Goal("within", 0.85, 0.95), what="share inside its CE90"),
            down("sim_motion_kalman_speed_rms_mps", at_most(0.5), what="speed RMS, Kalman"),
            down("sim_motion_kalman_heading_rms_deg", at_most(5), what="heading RMS, Kalman"),
            down("sim_motion_kalman_steady_speed_rms_mps", at_most(0.5), what="speed RMS, steady driving"),
            down("sim_motion_kalman_steady_heading_rms_deg", at_most(5), what="heading RMS, steady driving"),
        ),
        ("fixes_valid_fraction", "event_latency_*", "sim_*"),
    ),
    "objects": BenchFigures(
        "objects on the demo stack against the simulated world's truth",
        (
            down("list_rows_per_true_object", at_most(1.2), what="list rows per true object seen"),
            down("id_switches_per_object", at_most(0.1), what="identity switches per true object"),
            up("live_idf1", at_least(0.8), what="IDF1 of the live pipeline"),
            up("live_mota", what="MOTA of the live pipeline"),
            up("fusion_recall", at_least(0.9), what="objects both cameras saw, reported as one"),
            down("fusion_false_merge_rate", at_most(0.05), what="object ids covering two true objects"),
        ),
        ("true_objects", "list_rows", "fixes", "unmatched_fixes", "frames_scored", "seconds"),
    ),
    "overload": BenchFigures(
        "overload: the demo stack with a third camera, more than the machine carries",
        (
            down("lag_slope_s_per_min", at_most(0.1), what="growth of capture → stored lag"),
            down("lost_accepted", NONE, what="accepted fixes missing from the store"),
            down("lag_p99_s"),
        ),
        (
            "dropped_stale",
            "dropped_by_service",
            "fixes_measured",
            "fixes_published",
            "drained",
            "duration_s",
            "cameras",
        ),
    ),
    "recording": BenchFigures(
        "recording 720p H.264 + KLV per camera",
        (
            down("record_cpu_share_per_camera", at_most(0.02), what="share of one core per recorded camera"),
            down("offer_us_p99", what="the capture thread's cost per offered packet, p99"),
            down("seek_ms_p95", below(500), what="click on an event's Replay to its first-seen frame presented, p95"),
            down("seek_ms_p50", what="click on an event's Replay to its first-seen frame presented, median"),
            down("seek_ms_max", what="click on an event's Replay to its first-seen frame presented, slowest"),
        ),
        (
            "video_s",
            "width",
            "height",
            "fps",
            "bitrate_kbps",
            "segments",
            "recorded_mb",
            "record_cpu_s",
            "goal_share",
            "seeks",
            "goal_seek_ms",
        ),
    ),
    "scale": BenchFigures(
        "detection workers on a shared subscription",
        (
            up("ratio", at_least(1.8), judged=True, what="two workers' frames/s over one's"),
            down("duplicates", NONE, what="frames handled twice"),
            up("one_worker_fps"),
            up("two_worker_fps"),
        ),
        (
            "model",
            "cpus",
            "load_avg_1m",
            "bare_fps_1_thread",
            "published_fps",
            "worker_cores_used",
            "worker_cpu_ms_per_frame",
            "saturated",
            "runs_fps",
            "processed_per_worker",
            "seconds",
            "repeats",
        ),
    ),
    "sim": BenchFigures(
        "simulated cameras and LiDAR",
        (
            up("render_fps_1280x720", at_least(10), what="frames per CPU s, 1280×720"),
            up("thermal_fps_640x512", at_least(10), what="frames per CPU s, thermal 640×512"),
            up("lidar_scans_per_s", at_least(10), what="32 beams, one thread"),
            up("frame_fps_1280x720"),
        ),
        ("*_wall", "frames", "opencv_threads", "machine"),
    ),
    "soak": BenchFigures(
        "soak: 20 cameras at 5 fps, two USVs at 10 Hz",
        (
            down("lost", NONE, what="messages lost"),
            down("rss_growth", below(0.10), what="back end memory growth after warm-up"),
            up("events_per_s"),
            up("frames_analysed_per_s"),
            down("latency_p50_ms"),
            down("latency_p99_ms"),
        ),
        (
            "cameras",
            "fps",
            "usvs",
            "scan_hz",
            "seconds",
            "frames_published",
            "scans_published",
            "products",
            "lost_by_kind",
            "warmup_s",
            "rss_start_mb",
            "rss_end_mb",
            "rss_growth_by_service",
            "rss_growth_from_start",
            "rss_timeline_mb",
            "load_average_1min",
            "services_alive",
        ),
    ),
    "telemetry": BenchFigures(
        "telemetry readers, one hour of flight log per format",
        (
            down("*_hour_cpu_s", below(5), what="CPU s to read an hour of flight"),
            down("*_vs_*", judged=True, what="our reader's wall time over the reference library's"),
            up("*_samples_per_s"),
        ),
        ("flight_s", "*_samples", "*_file_mb", "*_hour_s"),
    ),
    "tiles": BenchFigures(
        "base layers: raster tiles through the back end, the map's first paint",
        (
            down("tile_p95_ms", below(20), what="tile request p95"),
            down("map_first_paint_ms", below(1500), what="login → map fully painted, median"),
            down("tile_over_health_p95", judged=True, what="tile p95 over a bare HTTP request's"),
            down("tile_p50_ms"),
            down("map_first_paint_cold_ms"),
        ),
        (
            "mbtiles_mb",
            "tiles_in_file",
            "requests",
            "raw_sqlite_p95_ms",
            "http_health_p95_ms",
            "paint_runs",
            "goal_tile_p95_ms",
            "goal_map_first_paint_ms",
        ),
    ),
    "tracking": BenchFigures(
        "tracking service vs bare tracker.update; MOT with a simulated detector",
        (
            up("trackers.*.ratio", at_least(0.9), judged=True, what="service frames/s over bare OpenCV's"),
            up("trackers.*.service_fps"),
            up("mot_simulated_detector.*.mota", at_least(0.9), what="MOTA, stand-in detector"),
            up("mot_simulated_detector.*.idf1", at_least(0.9), what="IDF1, stand-in detector"),
            up("mot_simulated_detector.*.hota"),
            down("mot_simulated_detector.*.id_switches"),
        ),
        ("trackers", "frames_per_round", "method", "frame_size", "jpeg_decode", "mot_simulated_detector", "machine"),
    ),
    "usv_fusion": BenchFigures(
        "USV fusion end to end, 12–20 obstacles per scene",
        (
            up("pairs_per_s", at_least(40), what="scan pairs fused per second"),
            down("p95_ms"),
            down("mean_ms"),
            up("pairs_per_cpu_s"),
            down("cpu_ms_per_pair"),
        ),
        (
            "pairs",
            "reports",
            "obstacles_per_report",
            "scene_obstacles",
            "goal_pairs_per_s",
            "meets_goal",
            "paper_fps",
            "machine",
        ),
    ),
}


def figure(run: str, path: str) -> Figure | None:
    """The table's figure for ``path`` of ``run``'s JSON; None when the run or the path has none declared."""
    declared = FIGURES.get(run)
    if declared is None:
        return None
    return next((f for f in declared.figures if fnmatchcase(path, f.path)), None)


def covered(run: str, key: str) -> bool:
    """Whether a top-level key of ``run``'s JSON is declared in the table (a figure or shown)."""
    declared = FIGURES.get(run)
    if declared is None:
        return False
    patterns = [f.path.split(".", 1)[0] for f in declared.figures] + [*declared.shown, *ALWAYS_SHOWN]
    return any(fnmatchcase(key, p) for p in patterns)
