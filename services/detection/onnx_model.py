"""An onnxruntime session with what the detectors need to know about it: input shape, metadata, class names."""

from __future__ import annotations

import ast
import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import onnxruntime as ort

from shared.inference import session_options

logger = logging.getLogger(__name__)


def parse_names(text: str) -> list[str]:
    """Class names from model metadata ``names``: Ultralytics' ``{0: 'person', ...}``, a list, or comma-separated."""
    try:
        value = ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return [name.strip() for name in text.split(",") if name.strip()]
    if isinstance(value, dict):
        return [str(value[k]) for k in sorted(value, key=int)]
    if isinstance(value, list | tuple):
        return [str(v) for v in value]
    raise ValueError(f"cannot read class names from {text!r}")


def parse_imgsz(text: str) -> tuple[int, int]:
    """(height, width) from metadata ``imgsz`` (``[640, 640]`` or ``640``)."""
    value = ast.literal_eval(text)
    if isinstance(value, int):
        return value, value
    height, width = (int(v) for v in value)
    return height, width


class OnnxModel:
    """One model loaded in onnxruntime (CPU unless providers say otherwise)."""

    def __init__(self, path: Path | str, threads: int | None = None, providers: Sequence[str] | None = None) -> None:
        options = session_options(threads)
        self.path = Path(path)
        self.session = ort.InferenceSession(
            str(self.path), options, providers=list(providers or ["CPUExecutionProvider"])
        )
        first = self.session.get_inputs()[0]
        self.input_name: str = first.name
        self.input_shape: list[int | str | None] = list(first.shape)
        self.output_names: list[str] = [o.name for o in self.session.get_outputs()]
        self.metadata: dict[str, str] = dict(self.session.get_modelmeta().custom_metadata_map)
        logger.info(
            "loaded %s: input %s %s, outputs %s", self.path.name, self.input_name, self.input_shape, self.output_names
        )

    @property
    def channels(self) -> int:
        """Input channels (1 or 3); 3 when the model leaves it dynamic."""
        value = self.input_shape[1] if len(self.input_shape) == 4 else None
        return value if isinstance(value, int) else 3

    @property
    def fixed_size(self) -> tuple[int, int] | None:
        """(height, width) of a fixed-size input, None when either is dynamic."""
        h, w = self.input_shape[2:4] if len(self.input_shape) == 4 else (None, None)
        return (h, w) if isinstance(h, int) and isinstance(w, int) else None

    @property
    def fixed_batch(self) -> int | None:
        """The batch size a fixed-batch model requires, None when the batch is dynamic."""
        value = self.input_shape[0] if self.input_shape else None
        return value if isinstance(value, int) else None

    def input_size(self, configured: tuple[int, int] | None) -> tuple[int, int]:
        """The (height, width) to letterbox to: configured, else the fixed input, else metadata imgsz, else 640."""
        if configured is not None:
            return configured
        if self.fixed_size is not None:
            return self.fixed_size
        if "imgsz" in self.metadata:
            return parse_imgsz(self.metadata["imgsz"])
        return 640, 640

    def names(self) -> list[str] | None:
        """Class names from the metadata, if it has them."""
        return parse_names(self.metadata["names"]) if "names" in self.metadata else None

    def run(self, batch: np.ndarray) -> list[np.ndarray]:
        """Every output for an NCHW float32 batch."""
        return [np.asarray(o) for o in self.session.run(None, {self.input_name: batch})]
