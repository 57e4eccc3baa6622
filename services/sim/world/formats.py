"""Annotation formats the exporter writes: VisDrone-DET, YOLO, COCO, MOT ground truth, WGS84 truth lines.

Class maps (documented in docs/simulation.md):
- VisDrone categories: 1 pedestrian (person), 4 car, 5 van, 6 truck.
- YOLO classes: 0 person, 1 vehicle. COCO categories: 1 person, 2 vehicle. MOT classes: 1 person, 3 vehicle.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from services.sim.world.actors import ActorKind, Category
from services.sim.world.truth import ObjectTruth

logger = logging.getLogger(__name__)

VISDRONE_CATEGORY = {ActorKind.PERSON: 1, ActorKind.CAR: 4, ActorKind.VAN: 5, ActorKind.TRUCK: 6}
YOLO_NAMES = ("person", "vehicle")
YOLO_CLASS = {Category.PERSON: 0, Category.VEHICLE: 1}
COCO_CATEGORIES = (
    {"id": 1, "name": "person", "supercategory": "person"},
    {"id": 2, "name": "vehicle", "supercategory": "vehicle"},
)
COCO_CATEGORY = {Category.PERSON: 1, Category.VEHICLE: 2}
MOT_CLASS = {Category.PERSON: 1, Category.VEHICLE: 3}


@dataclass(frozen=True)
class PixelBox:
    """An integer box covering a float box (image-edge coordinates): left, top, width, height."""

    left: int
    top: int
    width: int
    height: int


def integer_box(bbox: tuple[float, float, float, float]) -> PixelBox:
    """The smallest whole-pixel box containing ``bbox`` (x1, y1, x2, y2)."""
    x1, y1 = math.floor(bbox[0]), math.floor(bbox[1])
    x2, y2 = math.ceil(bbox[2]), math.ceil(bbox[3])
    return PixelBox(x1, y1, max(1, x2 - x1), max(1, y2 - y1))


def _level(share: float) -> int:
    """VisDrone level: 0 none (< 1 %), 1 partial (1-50 %), 2 heavy (> 50 %)."""
    if share < 0.01:
        return 0
    return 1 if share <= 0.5 else 2


def visdrone_lines(truths: Iterable[ObjectTruth]) -> str:
    """VisDrone-DET annotation text: ``left,top,width,height,score,category,truncation,occlusion``."""
    rows = []
    for o in truths:
        b = integer_box(o.bbox)
        trunc = min(1, _level(o.truncation))
        rows.append(
            f"{b.left},{b.top},{b.width},{b.height},1,{VISDRONE_CATEGORY[o.kind]},{trunc},{_level(o.occlusion)}"
        )
    return "".join(r + "\n" for r in rows)


def yolo_lines(truths: Iterable[ObjectTruth], width: int, height: int) -> str:
    """YOLO labels: ``class cx cy w h`` normalised to the image size."""
    rows = []
    for o in truths:
        x1, y1, x2, y2 = o.bbox
        rows.append(
            f"{YOLO_CLASS[o.category]} {(x1 + x2) / 2 / width:.6f} {(y1 + y2) / 2 / height:.6f} "
            f"{(x2 - x1) / width:.6f} {(y2 - y1) / height:.6f}"
        )
    return "".join(r + "\n" for r in rows)


def yolo_data_yaml(root: str, train: list[str], val: list[str]) -> str:
    """A YOLO ``data.yaml`` (Ultralytics layout): root path, image folders and class names."""

    def block(items: list[str]) -> str:
        return "".join(f"  - {i}\n" for i in items) if items else "  []\n"

    names = "".join(f"  {i}: {n}\n" for i, n in enumerate(YOLO_NAMES))
    return f"path: {root}\ntrain:\n{block(train)}val:\n{block(val)}nc: {len(YOLO_NAMES)}\nnames:\n{names}"


def mot_lines(frame: int, truths: Iterable[ObjectTruth]) -> str:
    """MOT ground-truth rows of one frame (1-based): ``frame,id,left,top,w,h,1,class,visibility``."""
    rows = []
    for o in truths:
        x1, y1, x2, y2 = o.bbox
        rows.append(
            f"{frame},{o.actor_id},{x1:.2f},{y1:.2f},{x2 - x1:.2f},{y2 - y1:.2f},1,{MOT_CLASS[o.category]},"
            f"{1.0 - o.occlusion:.3f}"
        )
    return "".join(r + "\n" for r in rows)


def truth_record(o: ObjectTruth, **frame_fields: Any) -> dict[str, Any]:
    """One JSON-lines record of an object's truth in a frame (WGS84 position, pixel, box, motion)."""
    return {
        **frame_fields,
        "actor_id": o.actor_id,
        "class": o.category.value,
        "kind": o.kind.value,
        "lat": o.lat,
        "lon": o.lon,
        "h_ellipsoid_m": o.h,
        "pixel_uv": [o.pixel[0], o.pixel[1]],
        "pixel_in_image": o.pixel_in_image,
        "bbox_xyxy": list(o.bbox),
        "truncation": round(o.truncation, 4),
        "occlusion": round(o.occlusion, 4),
        "visible_px": o.visible_px,
        "range_m": round(o.range_m, 3),
        "speed_mps": round(o.speed, 4),
        "heading_deg": round(o.heading_deg, 3),
        "velocity_en_mps": [round(o.ve, 4), round(o.vn, 4)],
    }


class CocoBuilder:
    """Accumulates images and annotations into one COCO detection JSON document."""

    def __init__(self) -> None:
        self.images: list[dict[str, Any]] = []
        self.annotations: list[dict[str, Any]] = []

    def add(self, file_name: str, width: int, height: int, truths: Iterable[ObjectTruth], **extra: Any) -> None:
        """Add one image and its objects."""
        image_id = len(self.images) + 1
        self.images.append({"id": image_id, "file_name": file_name, "width": width, "height": height, **extra})
        for o in truths:
            x1, y1, x2, y2 = o.bbox
            self.annotations.append(
                {
                    "id": len(self.annotations) + 1,
                    "image_id": image_id,
                    "category_id": COCO_CATEGORY[o.category],
                    "bbox": [round(x1, 2), round(y1, 2), round(x2 - x1, 2), round(y2 - y1, 2)],
                    "area": round((x2 - x1) * (y2 - y1), 2),
                    "iscrowd": 0,
                    "track_id": o.actor_id,
                    "attributes": {
                        "kind": o.kind.value,
                        "occlusion": round(o.occlusion, 4),
                        "truncation": round(o.truncation, 4),
                    },
                    "lat": o.lat,
                    "lon": o.lon,
                    "h_ellipsoid_m": o.h,
                }
            )

    def document(self, description: str) -> dict[str, Any]:
        """The COCO JSON object."""
        return {
            "info": {"description": description, "version": "1.0"},
            "licenses": [],
            "images": self.images,
            "annotations": self.annotations,
            "categories": list(COCO_CATEGORIES),
        }

    def dumps(self, description: str) -> str:
        """The COCO JSON text."""
        return json.dumps(self.document(description))
