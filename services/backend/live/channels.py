"""Live-stream channels: each is a collection whose documents carry a stream sequence, and a renderer.

``CHANNELS`` is every channel there is; a new one is a new row, for a collection whose writes take a
stream sequence number (``services.backend.store.sequence``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from services.backend.api.assets.service import telemetry_sample
from services.backend.api.obstacles.models import ObstacleItem
from services.backend.store import alerts, assets, commands, fixes, object_events, obstacles, tracks, zones
from services.backend.store.documents import public, to_model
from shared.contracts.assets import AssetStatus
from shared.contracts.detections import Detections
from shared.contracts.localization import LocalizedObject
from shared.contracts.tracks import TrackUpdate

Render = Callable[[dict[str, Any]], dict[str, Any]]


@dataclass(frozen=True, slots=True)
class Channel:
    """A named stream of one collection's sequenced documents."""

    name: str
    collection: str
    render: Render
    description: str


def _contract(model: Any) -> Render:
    return lambda doc: to_model(model, doc).model_dump(mode="json")


def _command_event(doc: dict[str, Any]) -> dict[str, Any]:
    out = public(doc)
    out["time"] = doc["time"].isoformat()
    return {k: v for k, v in out.items() if k != "id"} | {"entry_id": doc["_id"]}


def _alert(doc: dict[str, Any]) -> dict[str, Any]:
    return alerts.to_alert(doc).model_dump(mode="json")


def _zone_change(doc: dict[str, Any]) -> dict[str, Any]:
    if doc["action"] == "deleted":
        return {"id": doc["zone_id"], "deleted": True, "by": doc["by"], "at": doc["at"]}
    return dict(doc["zone"])


CHANNELS: dict[str, Channel] = {
    channel.name: channel
    for channel in (
        Channel("localized", fixes.LOCALIZED, _contract(LocalizedObject), "New localized objects (LocalizedObject)"),
        Channel("detections", fixes.DETECTIONS, _contract(Detections), "Per-frame detections (Detections)"),
        Channel("tracks", tracks.TRACK_UPDATES, _contract(TrackUpdate), "Track updates (TrackUpdate)"),
        Channel("assets", assets.ASSET_STATUS, _contract(AssetStatus), "Asset status changes (AssetStatus)"),
        Channel(
            "telemetry",
            assets.TELEMETRY,
            lambda doc: telemetry_sample(doc).model_dump(mode="json"),
            "Asset poses, downsampled (Telemetry)",
        ),
        Channel("obstacles", obstacles.OBSTACLES, _contract(ObstacleItem), "USV obstacles (ObstacleItem)"),
        Channel(
            "commands",
            commands.COMMAND_LOG,
            _command_event,
            "Command steps: issued, ack, timeout, unsent (command_id, event, status, ...)",
        ),
        Channel(
            "objects",
            object_events.OBJECT_LOG,
            lambda doc: object_events.to_event(doc).model_dump(mode="json"),
            "Object events as they change: new, update, end (ObjectEvent)",
        ),
        Channel("alerts", alerts.ALERT_LOG, _alert, "Alerts raised and acknowledged (Alert)"),
        Channel("zones", zones.ZONE_LOG, _zone_change, "Zones created or changed (Zone), or deleted ({id, deleted})"),
    )
}
