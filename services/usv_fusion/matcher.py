"""MGNN-DANet through onnxruntime: class probabilities (partner, obstacle, land, clutter) of suspected targets."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import onnxruntime as ort
from numpy.typing import NDArray

from services.usv_fusion.features import CLASSES, CONTEXT, N_POINTS, TargetInputs
from shared.inference import session_options

logger = logging.getLogger(__name__)


class ModelError(RuntimeError):
    """A model file that cannot be used by the fusion."""


@dataclass(frozen=True)
class Classification:
    """The network's answer for a batch of targets."""

    probs: NDArray[np.float32]
    """(B, 4) probabilities of partner, obstacle, land, clutter."""
    nodes: NDArray[np.float32]
    """(B, k, 3) virtual-node offsets from the target's centroid (m, canonical frame)."""


class OnnxMatcher:
    """An exported MGNN-DANet model: inputs ``points`` (B, N_POINTS, 4) and ``context`` (B, CONTEXT), outputs
    ``probs`` and ``nodes``."""

    def __init__(self, path: Path, *, threads: int = 1) -> None:
        if not path.is_file():
            raise ModelError(f"MGNN-DANet model not found: {path}")
        options = session_options(threads)
        options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        try:
            self.session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime raises its own exception types
            raise ModelError(f"cannot load {path}: {exc}") from exc
        meta = self.session.get_modelmeta().custom_metadata_map
        names = [i.name for i in self.session.get_inputs()]
        if names != ["points", "context"]:
            raise ModelError(f"{path} has inputs {names}, expected ['points', 'context']")
        if meta.get("classes", ",".join(CLASSES)) != ",".join(CLASSES):
            raise ModelError(f"{path} tells apart {meta.get('classes')}, expected {','.join(CLASSES)}")
        self.path = path
        self.virtual_nodes = int(meta.get("virtual_nodes", "0"))
        self.metadata = dict(meta)

    def classify(self, inputs: TargetInputs) -> Classification:
        """Probabilities and node offsets of every target in ``inputs`` (an empty batch gives empty arrays)."""
        if len(inputs) == 0:
            return Classification(
                np.zeros((0, len(CLASSES)), np.float32), np.zeros((0, self.virtual_nodes, 3), np.float32)
            )
        if inputs.points.shape[1:] != (N_POINTS, 4) or inputs.context.shape[1:] != (CONTEXT,):
            raise ValueError(f"inputs must be (B, {N_POINTS}, 4) and (B, {CONTEXT})")
        probs, nodes = self.session.run(None, {"points": inputs.points, "context": inputs.context})
        return Classification(np.asarray(probs, np.float32), np.asarray(nodes, np.float32))
