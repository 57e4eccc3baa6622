"""Single-object tracks: the update log, the latest state per track and its downsampled trajectory."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pymongo import UpdateOne

from services.backend.store.database import Db
from services.backend.store.documents import message_doc, revive_times
from services.backend.store.downsample import Downsampler
from services.backend.store.keys import bucket, sort_key
from services.backend.store.query import Window, one_of, page
from services.backend.store.writes import Writes
from shared.contracts.localization import LocalizedObject
from shared.contracts.tracks import TrackUpdate

TRACK_UPDATES = "track_updates"
TRACKS = "tracks"
TRACK_POINTS = "track_points"
TIMES = frozenset({"first_seen", "last_seen", "updated_at"})


def _track_ops(track_id: str, asset: str, camera: str, t: datetime, ident: str, now: datetime) -> list[UpdateOne]:
    """Create the track if needed and widen its first/last seen to include ``t``."""
    key = sort_key(t, ident)
    last_key = sort_key(t, track_id)
    return [
        UpdateOne(
            {"_id": track_id},
            {
                "$setOnInsert": {
                    "track_id": track_id,
                    "asset": asset,
                    "camera": camera,
                    "fk": "~",
                    "lk": "",
                    "state_key": "",
                    "fix_key": "",
                }
            },
            upsert=True,
        ),
        UpdateOne({"_id": track_id, "fk": {"$gt": key}}, {"$set": {"fk": key, "first_seen": t}}),
        UpdateOne({"_id": track_id, "lk": {"$lt": last_key}}, {"$set": {"lk": last_key, "last_seen": t}}),
        UpdateOne({"_id": track_id}, {"$set": {"updated_at": now}}),
    ]


def update_writes(message: TrackUpdate, now: datetime) -> Writes:
    """A tracker update is logged on the ``tracks`` channel and becomes the track's state when newest."""
    ref = message.frame
    state = {
        "tracker": message.tracker,
        "label": message.label,
        "state": message.state,
        "box": message.box.model_dump() if message.box else None,
        "confidence": message.confidence,
        "command_id": message.command_id,
        "frame_seq": ref.seq,
    }
    key = sort_key(ref.capture_time, message.id)
    ops = _track_ops(message.track_id, ref.asset, ref.camera, ref.capture_time, message.id, now)
    ops.append(UpdateOne({"_id": message.track_id, "state_key": {"$lt": key}}, {"$set": {**state, "state_key": key}}))
    doc = message_doc(message, key=ref.capture_time, seq=None, stored_at=now)
    return Writes(streamed=[(TRACK_UPDATES, doc)], updates=[(TRACKS, op) for op in ops])


def fix_writes(
    message: LocalizedObject,
    now: datetime,
    sampler: Downsampler,
    interval_s: float,
) -> Writes:
    """A localized fix of a track moves the track (position, speed and heading as localization gave them)
    and extends its trajectory."""
    track_id = message.object_id
    speed, heading = message.speed_mps, message.heading_deg
    fix = {
        "position": message.position.model_dump(),
        "uncertainty": message.uncertainty.model_dump(),
        "speed_mps": speed,
        "heading_deg": heading,
        "label": message.label,
        "score": message.score,
    }
    key = sort_key(message.capture_time, message.id)
    ops = _track_ops(track_id, message.asset, message.camera, message.capture_time, message.id, now)
    ops.append(UpdateOne({"_id": track_id, "fix_key": {"$lt": key}}, {"$set": {**fix, "fix_key": key}}))
    writes = Writes(updates=[(TRACKS, op) for op in ops])
    slot = bucket(message.capture_time, interval_s)
    if sampler.admit(track_id, slot):
        point = {
            "_id": f"{track_id}:{slot}",
            "track_id": track_id,
            "sk": key,
            "time": message.capture_time,
            "lat": message.position.lat,
            "lon": message.position.lon,
            "alt_m": message.position.alt_m,
            "speed_mps": speed,
            "heading_deg": heading,
            "stored_at": now,
        }
        writes.inserts.append((TRACK_POINTS, point))
    return writes


def conditions(
    *,
    assets: list[str] | None = None,
    cameras: list[str] | None = None,
    labels: list[str] | None = None,
    states: list[str] | None = None,
) -> dict[str, Any]:
    """The filter of a track query."""
    return {
        **one_of("asset", assets),
        **one_of("camera", cameras),
        **one_of("label", labels),
        **one_of("state", states),
    }


def find_page(db: Db, *, where: dict[str, Any], window: Window, limit: int) -> tuple[list[dict[str, Any]], str | None]:
    """A page of tracks ordered by when they were last seen."""
    docs, after = page(db[TRACKS], where, window, limit, field="lk")
    return [revive_times(d, TIMES) or d for d in docs], after


def get(db: Db, *, track_id: str) -> dict[str, Any] | None:
    """One track by id."""
    return revive_times(db[TRACKS].find_one({"_id": str(track_id)}), TIMES)


def trajectory(db: Db, *, track_ids: list[str], limit: int) -> dict[str, list[dict[str, Any]]]:
    """The newest ``limit`` trajectory points (all tracks together), oldest first, per track."""
    if not track_ids:
        return {}
    docs = list(db[TRACK_POINTS].find(one_of("track_id", track_ids)).sort("sk", -1).limit(limit))
    out: dict[str, list[dict[str, Any]]] = {t: [] for t in track_ids}
    for doc in reversed(docs):
        out[str(doc["track_id"])].append(doc)
    return out
