"""Factory for the single-object trackers behind one interface: ``init(frame, box)``, ``update(frame)``.

CSRT, KCF and MIL come from ``cv2``; Boosting, MedianFlow, MOSSE and TLD from ``cv2.legacy``. GOTURN and
OpenCV's DNN trackers (DaSiamRPN, Nano, ViT) run networks that the user supplies as files.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from services.tracking.boxes import Box, as_box
from services.tracking.goturn import GoturnModelError, GoturnTracker
from shared.contracts.tracks import TrackerKind

logger = logging.getLogger(__name__)

# cv2's type stubs do not list the tracking API; reach it untyped.
_cv2: Any = cv2


BUILTIN_KINDS: tuple[TrackerKind, ...] = (
    TrackerKind.CSRT,
    TrackerKind.KCF,
    TrackerKind.MIL,
    TrackerKind.BOOSTING,
    TrackerKind.MEDIANFLOW,
    TrackerKind.MOSSE,
    TrackerKind.TLD,
)


class UnknownTrackerKind(ValueError):
    """A tracker name that the platform does not know."""


class TrackerUnavailable(ValueError):
    """A known tracker that cannot be built here (its model files are missing or unreadable)."""


class TrackerInitError(RuntimeError):
    """The tracker refused the first frame and box."""


class TrackerModels(BaseModel):
    """Model files of the trackers that need them (ONNX)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    goturn: Path | None = Field(default=None, title="GOTURN network (ONNX, target and search crops in)")
    dasiamrpn_model: Path | None = Field(default=None, title="DaSiamRPN main network (ONNX)")
    dasiamrpn_kernel_cls1: Path | None = Field(default=None, title="DaSiamRPN classification kernel (ONNX)")
    dasiamrpn_kernel_r1: Path | None = Field(default=None, title="DaSiamRPN regression kernel (ONNX)")
    nano_backbone: Path | None = Field(default=None, title="NanoTrack backbone (ONNX)")
    nano_neckhead: Path | None = Field(default=None, title="NanoTrack neck and head (ONNX)")
    vit_net: Path | None = Field(default=None, title="ViT tracker network (ONNX)")


MODEL_FILES: dict[TrackerKind, tuple[str, ...]] = {
    TrackerKind.GOTURN: ("goturn",),
    TrackerKind.DASIAMRPN: ("dasiamrpn_model", "dasiamrpn_kernel_cls1", "dasiamrpn_kernel_r1"),
    TrackerKind.NANO: ("nano_backbone", "nano_neckhead"),
    TrackerKind.VIT: ("vit_net",),
}


class SingleObjectTracker(Protocol):
    """What every tracker offers."""

    def init(self, frame: np.ndarray, box: Box) -> None:
        """Start on ``frame`` with the target in ``box``."""

    def update(self, frame: np.ndarray) -> tuple[bool, Box, float | None]:
        """Track into ``frame``: (found, box, confidence or None when the tracker gives none)."""


class OpenCVTracker:
    """Adapter over one ``cv2`` or ``cv2.legacy`` tracker object."""

    def __init__(self, impl: Any, *, legacy: bool, scored: bool) -> None:
        self._impl = impl
        self._legacy = legacy
        self._scored = scored

    def init(self, frame: np.ndarray, box: Box) -> None:
        """Start on ``frame``; the non-legacy API takes whole pixels."""
        if self._legacy:
            if not self._impl.init(frame, tuple(float(v) for v in box)):
                raise TrackerInitError("the tracker refused the first frame and box")
        else:
            self._impl.init(frame, tuple(round(v) for v in box))

    def update(self, frame: np.ndarray) -> tuple[bool, Box, float | None]:
        """One tracking step."""
        ok, rect = self._impl.update(frame)
        score = float(self._impl.getTrackingScore()) if self._scored else None
        return bool(ok), as_box(rect), score


def parse_kind(name: str) -> TrackerKind:
    """Find a tracker kind by name, ignoring case; raises :class:`UnknownTrackerKind`."""
    for kind in TrackerKind:
        if kind.value.lower() == str(name).strip().lower():
            return kind
    known = ", ".join(k.value for k in TrackerKind)
    raise UnknownTrackerKind(f"unknown tracker kind {name!r}; known kinds: {known}")


def missing_model_files(kind: TrackerKind, models: TrackerModels) -> list[str]:
    """Describe each model file that ``kind`` needs and that is not supplied or not on disk."""
    missing = []
    for field in MODEL_FILES.get(kind, ()):
        path = getattr(models, field)
        env = f"INUS_TRACKING_MODELS__{field.upper()}"
        if path is None:
            missing.append(f"models.{field} (not set; set {env})")
        elif not Path(path).is_file():
            missing.append(f"models.{field} (no file at {path})")
    return missing


def available_kinds(models: TrackerModels) -> list[TrackerKind]:
    """The kinds that can be built here: the built-in ones and those whose model files exist."""
    return [k for k in TrackerKind if not missing_model_files(k, models)]


def _opencv(factory: Callable[[], Any], *, legacy: bool, scored: bool = False) -> OpenCVTracker:
    return OpenCVTracker(factory(), legacy=legacy, scored=scored)


def _dasiamrpn(models: TrackerModels) -> OpenCVTracker:
    params = _cv2.TrackerDaSiamRPN_Params()
    params.model = str(models.dasiamrpn_model)
    params.kernel_cls1 = str(models.dasiamrpn_kernel_cls1)
    params.kernel_r1 = str(models.dasiamrpn_kernel_r1)
    return _opencv(lambda: _cv2.TrackerDaSiamRPN_create(params), legacy=False, scored=True)


def _nano(models: TrackerModels) -> OpenCVTracker:
    params = _cv2.TrackerNano_Params()
    params.backbone = str(models.nano_backbone)
    params.neckhead = str(models.nano_neckhead)
    return _opencv(lambda: _cv2.TrackerNano_create(params), legacy=False, scored=True)


def _vit(models: TrackerModels) -> OpenCVTracker:
    params = _cv2.TrackerVit_Params()
    params.net = str(models.vit_net)
    return _opencv(lambda: _cv2.TrackerVit_create(params), legacy=False, scored=True)


_BUILDERS: dict[TrackerKind, Callable[[TrackerModels], SingleObjectTracker]] = {
    TrackerKind.CSRT: lambda _m: _opencv(_cv2.TrackerCSRT_create, legacy=False),
    TrackerKind.KCF: lambda _m: _opencv(_cv2.TrackerKCF_create, legacy=False),
    TrackerKind.MIL: lambda _m: _opencv(_cv2.TrackerMIL_create, legacy=False),
    TrackerKind.BOOSTING: lambda _m: _opencv(_cv2.legacy.TrackerBoosting_create, legacy=True),
    TrackerKind.MEDIANFLOW: lambda _m: _opencv(_cv2.legacy.TrackerMedianFlow_create, legacy=True),
    TrackerKind.MOSSE: lambda _m: _opencv(_cv2.legacy.TrackerMOSSE_create, legacy=True),
    TrackerKind.TLD: lambda _m: _opencv(_cv2.legacy.TrackerTLD_create, legacy=True),
    TrackerKind.GOTURN: lambda m: GoturnTracker(Path(str(m.goturn))),
    TrackerKind.DASIAMRPN: _dasiamrpn,
    TrackerKind.NANO: _nano,
    TrackerKind.VIT: _vit,
}


def create_tracker(kind: TrackerKind | str, models: TrackerModels | None = None) -> SingleObjectTracker:
    """Build a fresh tracker of ``kind``.

    Raises :class:`UnknownTrackerKind` for a name the platform does not know and :class:`TrackerUnavailable`
    naming the missing or unreadable model files.
    """
    kind = kind if isinstance(kind, TrackerKind) else parse_kind(kind)
    models = models or TrackerModels()
    missing = missing_model_files(kind, models)
    if missing:
        raise TrackerUnavailable(f"{kind.value} needs model files: " + "; ".join(missing))
    try:
        return _BUILDERS[kind](models)
    except (cv2.error, GoturnModelError, OSError, RuntimeError) as exc:
        raise TrackerUnavailable(f"{kind.value} could not load its model files: {exc}") from exc
