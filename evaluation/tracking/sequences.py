"""Reading and writing tracking sequences: OTB/UAV123 folders and MOT-style track files."""

from __future__ import annotations

import configparser
import logging
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

logger = logging.getLogger(__name__)

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp")
GROUNDTRUTH = "groundtruth_rect.txt"
_SEPARATORS = re.compile(r"[,\s]+")


class SequenceError(ValueError):
    """A folder or file that is not a readable sequence."""


@dataclass(frozen=True)
class OtbSequence:
    """Frames of one sequence in order and the target's box (x, y, w, h; NaN where absent) per frame."""

    name: str
    frames: list[Path]
    boxes: np.ndarray


@dataclass(frozen=True)
class MotSequence:
    """A MOTChallenge-style sequence: frames in order and ground-truth rows (frame, id, x, y, w, h)."""

    name: str
    frames: list[Path]
    truth: np.ndarray


def read_boxes(path: Path) -> np.ndarray:
    """Read one box per line, values separated by commas, tabs or spaces (``NaN`` allowed)."""
    rows = []
    for number, line in enumerate(Path(path).read_text().splitlines(), start=1):
        text = line.strip()
        if not text:
            continue
        values = [v for v in _SEPARATORS.split(text) if v]
        if len(values) != 4:
            raise SequenceError(f"{path}:{number}: expected 4 values (x, y, w, h), found {len(values)}")
        try:
            rows.append([float(v) for v in values])
        except ValueError as exc:
            raise SequenceError(f"{path}:{number}: {exc}") from exc
    return np.array(rows, dtype=np.float64).reshape(-1, 4)


def frame_paths(folder: Path) -> list[Path]:
    """The images of a sequence, from its ``img/`` folder when there is one, sorted by name."""
    folder = Path(folder)
    source = folder / "img" if (folder / "img").is_dir() else folder
    return sorted(p for p in source.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)


def load_otb(folder: Path) -> OtbSequence:
    """Load an OTB/UAV123-style sequence folder (``groundtruth_rect.txt`` and its frames)."""
    folder = Path(folder)
    truth = folder / GROUNDTRUTH
    if not truth.is_file():
        raise SequenceError(f"{folder} has no {GROUNDTRUTH}")
    boxes = read_boxes(truth)
    frames = frame_paths(folder)
    if not frames:
        raise SequenceError(f"{folder} has no frames ({', '.join(IMAGE_SUFFIXES)}) in it or in img/")
    if len(frames) != len(boxes):
        logger.warning(
            "%s: %d frames but %d boxes; using the first %d",
            folder,
            len(frames),
            len(boxes),
            min(len(frames), len(boxes)),
        )
    n = min(len(frames), len(boxes))
    return OtbSequence(name=folder.name, frames=frames[:n], boxes=boxes[:n])


def write_otb(folder: Path, frames: Sequence[np.ndarray], boxes: Sequence[Sequence[float] | None]) -> Path:
    """Write frames to ``img/0001.jpg``... and the boxes (NaN for None) to ``groundtruth_rect.txt``."""
    folder = Path(folder)
    (folder / "img").mkdir(parents=True, exist_ok=True)
    for i, frame in enumerate(frames, start=1):
        cv2.imwrite(str(folder / "img" / f"{i:04d}.jpg"), frame)
    lines = [",".join("NaN" for _ in range(4)) if b is None else ",".join(f"{v:g}" for v in b) for b in boxes]
    (folder / GROUNDTRUTH).write_text("\n".join(lines) + "\n")
    return folder


def read_mot(path: Path, *, ground_truth: bool = False) -> np.ndarray:
    """Read a MOT-style file (frame, id, x, y, w, h, ...) into rows of those six values.

    With ``ground_truth``, rows whose 7th value (the MOTChallenge "consider" flag) is 0 are left out.
    """
    rows = []
    for number, line in enumerate(Path(path).read_text().splitlines(), start=1):
        values = [v for v in _SEPARATORS.split(line.strip()) if v]
        if not values:
            continue
        if len(values) < 6:
            raise SequenceError(f"{path}:{number}: expected at least 6 values, found {len(values)}")
        numbers = [float(v) for v in values]
        if ground_truth and len(numbers) >= 7 and numbers[6] == 0:
            continue
        rows.append(numbers[:6])
    return np.array(rows, dtype=np.float64).reshape(-1, 6)


def write_mot(path: Path, rows: np.ndarray) -> Path:
    """Write rows (frame, id, x, y, w, h) as a MOTChallenge file (confidence 1, no world coordinates)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = [f"{int(r[0])},{int(r[1])},{r[2]:.2f},{r[3]:.2f},{r[4]:.2f},{r[5]:.2f},1,-1,-1,-1" for r in rows]
    path.write_text("\n".join(lines) + ("\n" if lines else ""))
    return path


def load_mot_sequence(folder: Path) -> MotSequence:
    """Load a sequence folder with ``gt/gt.txt`` and its images (``seqinfo.ini``'s imDir, else ``img1/``
    or ``images/``), as MOTChallenge and the platform's simulated world write them."""
    folder = Path(folder)
    truth_file = folder / "gt" / "gt.txt"
    if not truth_file.is_file():
        raise SequenceError(f"{folder} has no gt/gt.txt")
    names = ["img1", "images"]
    info = folder / "seqinfo.ini"
    if info.is_file():
        parser = configparser.ConfigParser()
        parser.read(info)
        names.insert(0, parser.get("Sequence", "imDir", fallback="img1"))
    image_dir = next((folder / n for n in names if (folder / n).is_dir()), None)
    if image_dir is None:
        raise SequenceError(f"{folder} has no image folder ({', '.join(names)})")
    frames = sorted(p for p in image_dir.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    return MotSequence(name=folder.name, frames=frames, truth=read_mot(truth_file, ground_truth=True))
