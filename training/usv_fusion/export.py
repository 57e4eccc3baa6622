"""Export a trained MGNN-DANet to ONNX, check onnxruntime against PyTorch, and save a reference batch."""

from __future__ import annotations

import json
import logging
import warnings
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import torch
from numpy.typing import NDArray

from services.usv_fusion.features import CLASSES, CONTEXT, N_POINTS, SCALE_M
from training.usv_fusion.model import Exported, MgnnDanet

logger = logging.getLogger(__name__)

OPSET = 17
REFERENCE_TARGETS = 16


def reference_path(model: Path) -> Path:
    """Where the reference batch of ``model`` lies (``name.reference.npz`` beside it)."""
    return model.with_name(model.stem + ".reference.npz")


def export_onnx(net: MgnnDanet, path: Path, val: dict[str, NDArray[np.generic]], summary: dict[str, object]) -> None:
    """Write ``net`` as ONNX with its metadata and a reference batch (inputs and PyTorch outputs)."""
    wrapped = Exported(net.eval(), SCALE_M).eval()
    points = torch.from_numpy(np.ascontiguousarray(val["points"][:REFERENCE_TARGETS], dtype=np.float32))
    context = torch.from_numpy(np.ascontiguousarray(val["context"][:REFERENCE_TARGETS], dtype=np.float32))
    path.parent.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the TorchScript exporter, kept for its simplicity
        torch.onnx.export(
            wrapped,
            (points, context),
            str(path),
            opset_version=OPSET,
            input_names=["points", "context"],
            output_names=["probs", "nodes"],
            dynamic_axes={
                "points": {0: "batch"},
                "context": {0: "batch"},
                "probs": {0: "batch"},
                "nodes": {0: "batch"},
            },
            dynamo=False,
        )
    val_summary = summary.get("val", {})
    metadata = {
        "model": "MGNN-DANet",
        "virtual_nodes": str(net.mgnn.k_nodes),
        "classes": ",".join(CLASSES),
        "n_points": str(N_POINTS),
        "context": str(CONTEXT),
        "scale_m": str(SCALE_M),
        "templates": str(len(t_classes)) if isinstance(t_classes := net.template_classes, torch.Tensor) else "?",
        "training_seeds": str(summary.get("seeds")),
        "best_epoch": str(summary.get("best_epoch")),
        "val_loss": str(val_summary.get("loss") if isinstance(val_summary, dict) else None),
    }
    model = onnx.load(str(path))
    del model.metadata_props[:]
    for key, value in metadata.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = key, value
    onnx.save(model, str(path))
    with torch.no_grad():
        probs, nodes = wrapped(points, context)
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    got_probs, got_nodes = session.run(None, {"points": points.numpy(), "context": context.numpy()})
    if not (np.allclose(probs.numpy(), got_probs, atol=1e-4) and np.allclose(nodes.numpy(), got_nodes, atol=1e-4)):
        raise RuntimeError("onnxruntime output differs from PyTorch's")
    np.savez_compressed(
        reference_path(path), points=points.numpy(), context=context.numpy(), probs=probs.numpy(), nodes=nodes.numpy()
    )
    logger.info("exported %s (%.0f kB): %s", path, path.stat().st_size / 1e3, json.dumps(metadata))
