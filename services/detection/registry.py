"""Detectors by name: the platform's models, the OBIA rule, a user's ONNX file or a detector config file."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from services.detection.detector import Detector, is_grey
from services.detection.obia import ObiaConfig, ObiaDetector
from services.detection.retinanet import RetinaNetConfig, RetinaNetDetector
from services.detection.yolo import YoloConfig, YoloDetector

logger = logging.getLogger(__name__)

MODELS_DIR = Path(__file__).resolve().parents[2] / "models"
BUILTIN_MODELS = {"thermal": "thermal_detector.onnx", "rgb": "rgb_detector.onnx"}
"""Platform detectors (YOLOv8 layout, metadata names and threshold) shipped in models/."""


def from_config(config: dict[str, Any], base: Path, name: str) -> Detector:
    """A detector from a config mapping with ``backend`` (yolo | retinanet | obia) and that backend's fields;
    a relative ``model`` path is taken relative to ``base``."""
    settings = dict(config)
    backend = settings.pop("backend", "yolo")
    if "model" in settings and not Path(settings["model"]).is_absolute():
        settings["model"] = base / settings["model"]
    if backend == "yolo":
        return YoloDetector(YoloConfig(**settings), name=name)
    if backend == "retinanet":
        return RetinaNetDetector(RetinaNetConfig(**settings), name=name)
    if backend == "obia":
        return ObiaDetector(ObiaConfig(**settings), name=name)
    raise ValueError(f"unknown detector backend {backend!r}; expected yolo, retinanet or obia")


def build_detector(name: str, models_dir: Path | None = None, threads: int | None = None) -> Detector:
    """The detector called ``name``.

    ``thermal`` / ``rgb``: the platform's models in models/; ``obia``: the thermal rule with the paper's
    parameters; ``yolo:PATH`` or ``PATH.onnx``: a YOLO-family ONNX model; ``retinanet:PATH``: a RetinaNet ONNX
    model; ``PATH.yaml`` / ``PATH.yml``: a detector config file (see ``from_config``). ``threads`` caps
    onnxruntime's threads (not for config files, which say their own).
    """
    folder = models_dir or MODELS_DIR
    if name == "obia":
        return ObiaDetector()
    if name in BUILTIN_MODELS:
        path = folder / BUILTIN_MODELS[name]
        if not path.is_file():
            raise FileNotFoundError(f"detector {name!r} needs {path}, which does not exist")
        return YoloDetector(YoloConfig(model=path, threads=threads), name=name)
    if name.startswith("retinanet:"):
        path = Path(name.removeprefix("retinanet:"))
        return RetinaNetDetector(RetinaNetConfig(model=path, threads=threads), name=path.stem)
    if name.startswith("yolo:") or name.endswith(".onnx"):
        path = Path(name.removeprefix("yolo:"))
        return YoloDetector(YoloConfig(model=path, threads=threads), name=path.stem)
    if name.endswith((".yaml", ".yml")):
        path = Path(name)
        return from_config(yaml.safe_load(path.read_text()) or {}, path.parent, path.stem)
    raise ValueError(f"unknown detector {name!r}: use thermal, rgb, obia, yolo:PATH, retinanet:PATH or a .yaml config")


def detector_files(name: str, models_dir: Path | None = None) -> tuple[Path, ...]:
    """The files the detector called ``name`` is built from (none for ``obia``): what a reload watches.

    A config file counts with the model file it names (read anew each time, so a changed ``model:`` counts).
    """
    folder = models_dir or MODELS_DIR
    if name == "obia":
        return ()
    if name in BUILTIN_MODELS:
        return (folder / BUILTIN_MODELS[name],)
    for prefix in ("retinanet:", "yolo:"):
        if name.startswith(prefix):
            return (Path(name.removeprefix(prefix)),)
    path = Path(name)
    if name.endswith((".yaml", ".yml")):
        try:
            config = yaml.safe_load(path.read_text()) or {}
        except (OSError, yaml.YAMLError):
            return (path,)
        model = config.get("model") if isinstance(config, dict) else None
        if isinstance(model, str):
            return (path, model_path if (model_path := Path(model)).is_absolute() else path.parent / model_path)
        return (path,)
    return (path,)


def default_detector_name(image: np.ndarray) -> str:
    """The detector a camera of this image's kind uses: ``thermal`` for one-channel frames, else ``rgb``."""
    return "thermal" if is_grey(image) else "rgb"
