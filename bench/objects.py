"""Objects as the officer sees them, scored against the simulated world's truth, on the stack ``make demo`` starts.

Starts ``python -m services.stack`` with the demo's defaults (only ports and the run folder differ), lets it run
``--seconds`` after the first stored fix, then reads what the back end stored: the object events (one list row
per object), the localized fixes with their object ids, and the frames the detector scored. The simulated
world is a pure function of world time and its seed, and every simulated camera runs on the world's one clock
(``INUS_SIM_WORLD_EPOCH``), so the truth of each scored frame is rendered again here: the actors in view with
at least ``MIN_VISIBLE_PX`` visible pixels, at their true positions.

A fix matches the nearest true actor of its class in that frame within its gate (``GATE_M`` or 1.5 x its CE90,
at most ``MAX_GATE_M``), one actor per fix (Hungarian, motmetrics).

- ``list_rows_per_true_object``: object rows the officer's list held (each object id once, ended or not) per true
  actor matched at least once (goal <= 1.2). Rows of two cameras on one actor count twice: what the list shows.
- ``id_switches_per_object``: changes of the object id a true actor is matched to, per camera, summed, per actor
  (goal <= 0.1).
- ``live_idf1`` / ``live_mota``: IDF1 and MOTA of the whole live pipeline (detection, tracking, localization,
  the back end) against the truth in view, over the scored frames of both cameras (goal IDF1 >= 0.8).
- ``fusion_recall``: share of actors seen by both cameras within ``FUSION_WINDOW_S`` that one object id covers in
  both (goal >= 0.9); ``fusion_false_merge_rate``: share of object ids matched to more than one actor (<= 0.05).

Run: .venv/bin/python -m bench.objects [--seconds 120] [--quick]
"""

from __future__ import annotations

import argparse
import itertools
import json
import logging
import re
import sys
import tempfile
import time
import urllib.request
from collections import defaultdict
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import motmetrics as mm
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from bench.support.polling import wait_until  # noqa: E402
from bench.support.stack import RunningStack, demo_stack  # noqa: E402
from bench.support.stored import stored_time  # noqa: E402
from services.sim.world.asset import WorldAssetSettings  # noqa: E402
from services.sim.world.config import WorldConfig  # noqa: E402
from services.sim.world.presets import resolve  # noqa: E402
from services.sim.world.render import RenderOptions  # noqa: E402
from services.sim.world.scene import World, get_world  # noqa: E402
from services.sim.world.simcam import SimulatedCamera  # noqa: E402
from services.stack.platform import load_platform  # noqa: E402
from shared.geometry.geodesy import LocalOrigin, geodetic_to_ned  # noqa: E402

KEYS = (
    "list_rows_per_true_object",
    "id_switches_per_object",
    "live_idf1",
    "live_mota",
    "fusion_recall",
    "fusion_false_merge_rate",
    "true_objects",
    "list_rows",
    "fixes",
    "unmatched_fixes",
    "frames_scored",
    "seconds",
    "quick",
)
"""The keys of the JSON object this bench prints."""
CAMERAS = ("uav1/rgb", "mast1/thermal")
MIN_VISIBLE_PX = 64
"""Visible pixels an actor needs to count as in view (about 8 x 8)."""
MIN_HEIGHT_PX = 12
"""Box height it needs (the detectors' smallest objects; the RGB model card has where it fails)."""
MAX_OCCLUSION = 0.5
"""Share of its silhouette others may hide."""
QUICK_FRAMES = 30
"""Frames scored per camera in quick mode (evenly spread): the truth is rendered again for each."""
GATE_M = 5.0
MAX_GATE_M = 25.0
FUSION_WINDOW_S = 1.0
STACK_UP = re.compile(r"stack up: MQTT_URL=(\S+) MONGO_URI=(\S+?);")


@dataclass(frozen=True)
class Fix:
    """One stored fix: which object the platform says it is, of what class, where, and how far it may be off."""

    object_id: str
    label: str
    lat: float
    lon: float
    gate_m: float


def database(stack: RunningStack) -> Any:
    """The stack's database, from the line it prints when it is up."""
    from pymongo import MongoClient

    found = wait_until(lambda: next((m for line in list(stack.lines) if (m := STACK_UP.search(line))), None), 60)
    if found is None:
        raise RuntimeError("the stack printed no 'stack up' line:\n" + stack.tail())
    return MongoClient(found.group(2), serverSelectionTimeoutMS=10_000)["inus"]


def world_clock() -> tuple[World, datetime]:
    """The demo's world and its world time 0, as the platform description gives them to the simulated assets."""
    env = load_platform().env("sim-uav1", "stack")
    seed = int(env.get("INUS_SIM_WORLD_SEED", WorldAssetSettings.model_fields["seed"].default))
    return get_world(WorldConfig(seed=seed)), datetime.fromisoformat(env["INUS_SIM_WORLD_EPOCH"])


def truth_in_view(camera: SimulatedCamera, t: float) -> list[tuple[int, str, float, float]]:
    """(actor id, class, lat, lon) of every actor in view at world time ``t`` with enough visible pixels."""
    frame = camera.frame(0, t)
    return [
        (o.actor_id, str(o.category), o.lat, o.lon)
        for o in frame.result.truths
        if o.visible_px >= MIN_VISIBLE_PX and o.bbox[3] - o.bbox[1] >= MIN_HEIGHT_PX and o.occlusion <= MAX_OCCLUSION
    ]


def distances(truth: list[tuple[int, str, float, float]], fixes: list[Fix]) -> np.ndarray:
    """Metres between each true actor and each fix of its class, NaN beyond the fix's gate or across classes."""
    out = np.full((len(truth), len(fixes)), np.nan)
    if not fixes:
        return out
    lats = np.array([f.lat for f in fixes])
    lons = np.array([f.lon for f in fixes])
    gates = np.array([f.gate_m for f in fixes])
    labels = np.array([f.label for f in fixes])
    for i, (_, label, lat, lon) in enumerate(truth):
        ned = geodetic_to_ned(lats, lons, np.zeros(len(fixes)), LocalOrigin(lat, lon, 0.0))
        d = np.hypot(ned[:, 0], ned[:, 1])
        out[i] = np.where((labels == label) & (d <= gates), d, np.nan)
    return out


def stored_fixes(db: Any, since: datetime) -> dict[tuple[str, int], list[Fix]]:
    """The tracked fixes captured after ``since``, by camera and frame."""
    fixes: dict[tuple[str, int], list[Fix]] = defaultdict(list)
    for doc in db["localized"].find({"tracked": True}):
        if stored_time(doc["capture_time"]) < since:
            continue
        camera = f"{doc['asset']}/{doc['camera']}"
        ce90 = (doc.get("uncertainty") or {}).get("ce90_m") or 0.0
        gate = min(MAX_GATE_M, max(GATE_M, 1.5 * float(ce90)))
        pos = doc["position"]
        fixes[(camera, int(doc["frame_seq"]))].append(
            Fix(str(doc["object_id"]), doc["label"], float(pos["lat"]), float(pos["lon"]), gate)
        )
    return fixes


def scored_frames(db: Any, epoch: datetime, since: datetime, most: int | None) -> dict[str, dict[int, float]]:
    """World time of each frame the detector scored after ``since``, by camera and frame number (at most
    ``most`` per camera, evenly spread)."""
    frames: dict[str, dict[int, float]] = defaultdict(dict)
    for doc in db["detections"].find({}, {"frame": 1}):
        frame = doc["frame"]
        camera = f"{frame['asset']}/{frame['camera']}"
        captured = stored_time(frame["capture_time"])
        if camera in CAMERAS and captured >= since:
            frames[camera][int(frame["seq"])] = (captured - epoch).total_seconds()
    if most is None:
        return frames
    kept: dict[str, dict[int, float]] = {}
    for camera, by_seq in frames.items():
        seqs = sorted(by_seq)
        picked = {seqs[round(i)] for i in np.linspace(0, len(seqs) - 1, min(most, len(seqs)))} if seqs else set()
        kept[camera] = {seq: by_seq[seq] for seq in picked}
    return defaultdict(dict, kept)


@dataclass
class Matches:
    """Who was matched to whom, over every scored frame."""

    by_actor: dict[int, list[tuple[str, float, str]]]
    """Each true actor's matches: (camera, world time, object id), in time order per camera."""
    by_object: dict[str, set[int]]
    """Each object id's true actors."""
    unmatched: int


def match(
    world: World, frames: dict[str, dict[int, float]], fixes: dict[tuple[str, int], list[Fix]]
) -> tuple[list[Any], Matches]:
    """One motmetrics accumulator per camera over its scored frames, and the matches they made."""
    accumulators = []
    found = Matches(defaultdict(list), defaultdict(set), 0)
    numbers: dict[str, int] = {}  # motmetrics takes numeric ids: an object id's number
    for name in CAMERAS:
        camera = SimulatedCamera(world, resolve(name), world.cfg.seed, RenderOptions())
        acc = mm.MOTAccumulator(auto_id=True)
        times: dict[int, float] = {}
        for seq, t in sorted(frames[name].items(), key=lambda item: item[1]):
            truth = truth_in_view(camera, t)
            hyps = fixes.get((name, seq), [])
            hyp_ids = [numbers.setdefault(h.object_id, len(numbers)) for h in hyps]
            frame_id = acc.update([a for a, *_ in truth], hyp_ids, distances(truth, hyps))
            times[frame_id] = t
        names = {number: object_id for object_id, number in numbers.items()}
        for (frame_id, _), event in acc.mot_events.iterrows():
            if event["Type"] in ("MATCH", "SWITCH"):
                object_id = names[int(event["HId"])]
                found.by_actor[int(event["OId"])].append((name, times[frame_id], object_id))
                found.by_object[object_id].add(int(event["OId"]))
            elif event["Type"] == "FP":
                found.unmatched += 1
        accumulators.append(acc)
    return accumulators, found


def _switches(seen: list[tuple[str, float, str]]) -> int:
    """Changes of object id along each camera's matches of one actor."""
    count = 0
    for camera in CAMERAS:
        ids = [object_id for cam, _, object_id in seen if cam == camera]
        count += sum(1 for a, b in itertools.pairwise(ids) if a != b)
    return count


def _fusion(seen: list[tuple[str, float, str]]) -> tuple[bool, bool]:
    """Whether both cameras saw the actor within FUSION_WINDOW_S, and whether one object id covered it in both."""
    first, second = ([(t, o) for cam, t, o in seen if cam == camera] for camera in CAMERAS)
    together = [(a, b) for ta, a in first for tb, b in second if abs(ta - tb) <= FUSION_WINDOW_S]
    return bool(together), any(a == b for a, b in together)


def _seen_since(event: dict[str, Any], since: datetime) -> bool:
    """Whether an object event's object was still seen after ``since`` (a row of the window)."""
    return "last_seen" in event and stored_time(event["last_seen"]) >= since


def _figure(value: Any) -> float | None:
    return None if value is None or not np.isfinite(value) else round(float(value), 3)


def score(
    db: Any, world: World, epoch: datetime, since: datetime, most_frames: int | None = None
) -> dict[str, float | int | None]:
    """Every figure of the module docstring from what the stack stored after ``since``."""
    fixes = stored_fixes(db, since)
    frames = scored_frames(db, epoch, since, most_frames)
    accumulators, found = match(world, frames, fixes)
    summary = mm.metrics.create().compute_many(
        accumulators, metrics=["idf1", "mota"], names=list(CAMERAS), generate_overall=True
    )
    true_objects = len(found.by_actor)
    rows = {
        str(e["object_id"])
        for e in db["object_events"].find({}, {"object_id": 1, "last_seen": 1})
        if _seen_since(e, since)
    }
    fusion = [_fusion(seen) for seen in found.by_actor.values()]
    both = [fused for together, fused in fusion if together]
    merged = sum(1 for actors in found.by_object.values() if len(actors) > 1)
    return {
        "list_rows_per_true_object": round(len(rows) / true_objects, 3) if true_objects else None,
        "id_switches_per_object": (
            round(sum(_switches(seen) for seen in found.by_actor.values()) / true_objects, 3) if true_objects else None
        ),
        "live_idf1": _figure(summary.loc["OVERALL", "idf1"]),
        "live_mota": _figure(summary.loc["OVERALL", "mota"]),
        "fusion_recall": round(sum(both) / len(both), 3) if both else None,
        "fusion_false_merge_rate": round(merged / len(found.by_object), 3) if found.by_object else None,
        "true_objects": true_objects,
        "list_rows": len(rows),
        "fixes": sum(len(v) for v in fixes.values()),
        "unmatched_fixes": found.unmatched,
        "frames_scored": sum(len(v) for v in frames.values()),
    }


def login(stack: RunningStack) -> None:
    """Log in as the printed admin once, as the officer would, so the stack is known to serve the workstation."""
    body = json.dumps({"username": stack.username, "password": stack.password}).encode()
    request = urllib.request.Request(
        stack.url + "/api/v1/auth/login", data=body, headers={"Content-Type": "application/json"}
    )
    with urllib.request.urlopen(request, timeout=30) as res:
        if res.status != 200:
            raise RuntimeError(f"login refused: {res.status}")


def run(seconds: float, most_frames: int | None = None) -> dict[str, Any]:
    """Run the demo stack ``seconds`` past its first stored fix and score what it stored."""
    world, epoch = world_clock()
    with tempfile.TemporaryDirectory(prefix="inus-bench-objects-") as tmp, demo_stack(Path(tmp)) as stack:
        login(stack)
        db = database(stack)
        first = wait_until(lambda: db["localized"].find_one({"tracked": True}, {"capture_time": 1}), 240)
        if first is None:
            raise RuntimeError("no tracked fix stored in 240 s:\n" + stack.tail())
        since = stored_time(first["capture_time"])
        time.sleep(seconds)
        figures = score(db, world, epoch, since, most_frames)
    return {**figures, "seconds": seconds}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=120.0, help="how long to run past the first fix")
    parser.add_argument("--quick", action="store_true", help="20 s, 30 frames per camera (the test suite's mode)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    result = run(20.0, QUICK_FRAMES) if args.quick else run(args.seconds)
    print(json.dumps({**result, "quick": args.quick}))


if __name__ == "__main__":
    main()
