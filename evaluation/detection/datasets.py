"""Readers for annotated image sets: VisDrone, YOLO, COCO JSON and Pascal VOC XML, mapped to platform classes."""

from __future__ import annotations

import json
import logging
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, get_args

import cv2
import yaml

from services.detection.classes import IGNORE, ClassMap

logger = logging.getLogger(__name__)

Format = Literal["visdrone", "yolo", "coco", "voc"]
FORMATS: tuple[str, ...] = get_args(Format)
IMAGE_SUFFIXES = frozenset({".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff"})

VISDRONE_CATEGORIES: tuple[str, ...] = (
    "ignored regions",
    "pedestrian",
    "people",
    "bicycle",
    "car",
    "van",
    "truck",
    "tricycle",
    "awning-tricycle",
    "bus",
    "motor",
    "others",
)
"""VisDrone-DET object_category values 0..11."""


@dataclass(frozen=True)
class GtBox:
    """One ground-truth box in pixels; ``label`` is a platform class or IGNORE, ``source`` the dataset's name."""

    x1: float
    y1: float
    x2: float
    y2: float
    label: str
    source: str


@dataclass(frozen=True)
class Sample:
    """An image file and its ground truth (platform classes and ignore regions)."""

    image: Path
    boxes: tuple[GtBox, ...]

    @property
    def objects(self) -> tuple[GtBox, ...]:
        """The boxes that count (not ignore regions)."""
        return tuple(b for b in self.boxes if b.label != IGNORE)

    @property
    def ignores(self) -> tuple[GtBox, ...]:
        """The ignore regions (DontCare, VOC difficult, COCO crowd, VisDrone ignored)."""
        return tuple(b for b in self.boxes if b.label == IGNORE)


def list_images(images_dir: Path, split: Path | None = None) -> list[Path]:
    """Image files of ``images_dir`` (sorted), restricted to the names (stems or file names) listed in ``split``."""
    images = sorted(p for p in Path(images_dir).iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if split is None:
        return images
    wanted = {Path(line.strip()).stem for line in Path(split).read_text().splitlines() if line.strip()}
    chosen = [p for p in images if p.stem in wanted]
    missing = len(wanted) - len(chosen)
    if missing:
        logger.warning("%d names of %s have no image in %s", missing, split, images_dir)
    return chosen


def _mapped(raw: Iterable[tuple[float, float, float, float, str, bool]], class_map: ClassMap) -> tuple[GtBox, ...]:
    """GtBoxes for (x1, y1, x2, y2, source name, ignore flag) rows, dropping classes the platform lacks."""
    out = []
    for x1, y1, x2, y2, name, ignore in raw:
        label = IGNORE if ignore else class_map(name)
        if label is None or x2 <= x1 or y2 <= y1:
            continue
        out.append(GtBox(float(x1), float(y1), float(x2), float(y2), label, name))
    return tuple(out)


def read_voc(path: Path, class_map: ClassMap) -> tuple[GtBox, ...]:
    """Boxes of one Pascal VOC XML file; ``difficult`` objects become ignore regions."""
    root = ET.parse(path).getroot()
    rows: list[tuple[float, float, float, float, str, bool]] = []
    for obj in root.iter("object"):
        name = (obj.findtext("name") or "").strip()
        box = obj.find("bndbox")
        if box is None:
            continue
        x1, y1, x2, y2 = (float(box.findtext(k) or "nan") for k in ("xmin", "ymin", "xmax", "ymax"))
        difficult = (obj.findtext("difficult") or "0").strip() == "1"
        rows.append((x1, y1, x2, y2, name, difficult))
    return _mapped(rows, class_map)


def read_visdrone(path: Path, class_map: ClassMap) -> tuple[GtBox, ...]:
    """Boxes of one VisDrone-DET text file (left, top, width, height, score, category, truncation, occlusion).

    Category 0 ("ignored regions") and rows whose score column is 0 become ignore regions.
    """
    rows = []
    for line in path.read_text().splitlines():
        fields = [f for f in line.replace(",", " ").split() if f]
        if len(fields) < 6:
            continue
        left, top, width, height = (float(v) for v in fields[:4])
        score, category = int(float(fields[4])), int(float(fields[5]))
        name = VISDRONE_CATEGORIES[category] if 0 <= category < len(VISDRONE_CATEGORIES) else str(category)
        rows.append((left, top, left + width, top + height, name, category == 0 or score == 0))
    return _mapped(rows, class_map)


def read_yolo(path: Path, names: Sequence[str], width: int, height: int, class_map: ClassMap) -> tuple[GtBox, ...]:
    """Boxes of one YOLO text file (class cx cy w h, normalised to the image size)."""
    rows = []
    for line in path.read_text().splitlines():
        fields = line.split()
        if len(fields) < 5:
            continue
        cls = int(float(fields[0]))
        cx, cy, w, h = (float(v) for v in fields[1:5])
        name = names[cls] if 0 <= cls < len(names) else str(cls)
        rows.append(
            (
                (cx - w / 2) * width,
                (cy - h / 2) * height,
                (cx + w / 2) * width,
                (cy + h / 2) * height,
                name,
                False,
            )
        )
    return _mapped(rows, class_map)


def yolo_names(labels_dir: Path, images_dir: Path) -> list[str]:
    """Class names of a YOLO data set: ``data.yaml``/``dataset.yaml`` (``names`` list or dict) or ``classes.txt``.

    Looked up in the labels folder, the images folder and their parents.
    """
    folders = [labels_dir, images_dir, labels_dir.parent, images_dir.parent]
    for folder in folders:
        for yaml_name in ("data.yaml", "dataset.yaml"):
            candidate = folder / yaml_name
            if candidate.is_file():
                return names_from_yaml(candidate)
        classes = folder / "classes.txt"
        if classes.is_file():
            return [line.strip() for line in classes.read_text().splitlines() if line.strip()]
    raise FileNotFoundError(f"no data.yaml, dataset.yaml or classes.txt near {labels_dir}")


def names_from_yaml(path: Path) -> list[str]:
    """The ``names`` of a YOLO data.yaml, as a list indexed by class id."""
    data = yaml.safe_load(path.read_text()) or {}
    names = data.get("names")
    if isinstance(names, Mapping):
        return [str(names[k]) for k in sorted(names, key=int)]
    if isinstance(names, list):
        return [str(n) for n in names]
    raise ValueError(f"{path} has no 'names' list or mapping")


def read_coco(path: Path, class_map: ClassMap) -> dict[str, tuple[GtBox, ...]]:
    """Boxes per image file name (basename) of a COCO JSON file; ``iscrowd`` boxes become ignore regions."""
    data = json.loads(path.read_text())
    categories = {c["id"]: str(c["name"]) for c in data.get("categories", [])}
    files = {img["id"]: Path(img["file_name"]).name for img in data.get("images", [])}
    rows: dict[str, list[tuple[float, float, float, float, str, bool]]] = {name: [] for name in files.values()}
    for ann in data.get("annotations", []):
        x, y, w, h = (float(v) for v in ann["bbox"])
        name = categories.get(ann["category_id"], str(ann["category_id"]))
        rows[files[ann["image_id"]]].append((x, y, x + w, y + h, name, bool(ann.get("iscrowd", 0))))
    return {name: _mapped(r, class_map) for name, r in rows.items()}


def _coco_file(labels: Path) -> Path:
    if labels.is_file():
        return labels
    candidates = sorted(labels.glob("*.json"))
    if len(candidates) != 1:
        raise FileNotFoundError(f"expected one COCO .json file in {labels}, found {len(candidates)}")
    return candidates[0]


def image_size(path: Path) -> tuple[int, int]:
    """(width, height) of an image file."""
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise ValueError(f"cannot read image {path}")
    return int(image.shape[1]), int(image.shape[0])


def load_dataset(
    images_dir: Path | str,
    labels: Path | str,
    fmt: Format,
    *,
    split: Path | str | None = None,
    class_map: Mapping[str, str | None] | None = None,
    names: Sequence[str] | None = None,
) -> list[Sample]:
    """Samples of an annotated image set with boxes mapped to platform classes.

    ``labels`` is the annotations folder (one file per image, same stem; a missing file means no objects)
    or, for COCO, the JSON file or a folder holding exactly one. ``split`` lists the image names to keep.
    ``names`` gives YOLO class names when no data.yaml/classes.txt lies near the labels.
    """
    if fmt not in FORMATS:
        raise ValueError(f"unknown annotation format {fmt!r}; expected one of {FORMATS}")
    images_dir, labels = Path(images_dir), Path(labels)
    mapper = ClassMap(class_map)
    images = list_images(images_dir, Path(split) if split is not None else None)
    coco = read_coco(_coco_file(labels), mapper) if fmt == "coco" else {}
    yolo_classes = list(names) if names is not None else (yolo_names(labels, images_dir) if fmt == "yolo" else [])
    samples = []
    unlabelled = 0
    for image in images:
        if fmt == "coco":
            boxes = coco.get(image.name)
            unlabelled += boxes is None
            samples.append(Sample(image, boxes or ()))
            continue
        label_file = labels / (image.stem + (".xml" if fmt == "voc" else ".txt"))
        if not label_file.is_file():
            unlabelled += 1
            samples.append(Sample(image, ()))
            continue
        if fmt == "voc":
            boxes = read_voc(label_file, mapper)
        elif fmt == "visdrone":
            boxes = read_visdrone(label_file, mapper)
        else:
            boxes = read_yolo(label_file, yolo_classes, *image_size(image), mapper)
        samples.append(Sample(image, boxes))
    if unlabelled:
        logger.info("%d of %d images have no annotation (taken as empty)", unlabelled, len(images))
    return samples
