"""Export a trained centre-point detector to ONNX (YOLOv8 layout) and choose its score threshold on val."""

from __future__ import annotations

import argparse
import json
import logging
import math
import warnings
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import torch

from evaluation.detection.evaluate import best_threshold, run_detector, summarise
from services.detection.classes import PLATFORM_CLASSES
from services.detection.yolo import YoloConfig, YoloDetector
from training.detection.model import MAX_STRIDE, CentreNet, YoloV8Head

logger = logging.getLogger(__name__)

OPSET = 17
NMS_IOU = 0.5
MIN_THRESHOLD = 0.05
DATA_CREDITS = {
    "hit-uav": "Trained on HIT-UAV (J. Suo, T. Wang, X. Zhang, H. Chen, W. Zhou, W. Shi, Scientific Data 10, 227, "
    "2023, doi:10.1038/s41597-023-02066-6), licensed CC BY 4.0",
}
"""Credit owed by models trained on a known data set, by the data folder's name (lower case)."""


def export_onnx(net: CentreNet, path: Path, height: int, width: int, metadata: dict[str, str]) -> None:
    """Write ``net`` as ONNX (input ``images`` [B, C, H, W] in [0, 1], output ``output0`` [B, 4 + C, N])."""
    head = YoloV8Head(net.eval(), height, width).eval()
    dummy = torch.rand(1, net.in_channels, height, width)
    path.parent.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # the TorchScript exporter, kept for its simplicity
        torch.onnx.export(
            head,
            (dummy,),
            str(path),
            opset_version=OPSET,
            input_names=["images"],
            output_names=["output0"],
            dynamic_axes={"images": {0: "batch"}, "output0": {0: "batch"}},
            dynamo=False,
        )
    with torch.no_grad():
        attributes, boxes = head(dummy).shape[1:]
    set_output_shape(path, attributes, boxes)
    set_metadata(path, metadata)
    with torch.no_grad():
        expected = head(dummy).numpy()
    got = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"]).run(None, {"images": dummy.numpy()})[0]
    if not np.allclose(expected[:, :4], got[:, :4], atol=1e-2) or not np.allclose(
        expected[:, 4:], got[:, 4:], atol=1e-4
    ):
        raise RuntimeError("onnxruntime output differs from PyTorch's")
    logger.info("exported %s (%.2f MB)", path, path.stat().st_size / 1e6)


def set_output_shape(path: Path, attributes: int, boxes: int) -> None:
    """Write the static output shape ``[batch, attributes, boxes]`` the exporter leaves symbolic."""
    model = onnx.load(str(path))
    dims = model.graph.output[0].type.tensor_type.shape.dim
    dims[1].ClearField("dim_param")
    dims[1].dim_value = attributes
    dims[2].ClearField("dim_param")
    dims[2].dim_value = boxes
    onnx.checker.check_model(model)
    onnx.save(model, str(path))


def set_metadata(path: Path, metadata: dict[str, str]) -> None:
    """Add or replace metadata entries of an ONNX file."""
    model = onnx.load(str(path))
    props = {p.key: p.value for p in model.metadata_props}
    props.update(metadata)
    del model.metadata_props[:]
    for key, value in props.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = key, value
    onnx.save(model, str(path))


def export_and_calibrate(net: CentreNet, args: argparse.Namespace) -> dict[str, object]:
    """Export, pick the score threshold that maximises Q (persons and vehicles pooled) on the val split,
    store it in the model's metadata, and write OUT/metrics.json."""
    from training.detection.train import load, resolve_data

    height, width = args.imgsz
    path: Path = args.export or args.out / "model.onnx"
    metadata = {
        "names": repr(dict(enumerate(PLATFORM_CLASSES))),
        "imgsz": repr([height, width]),
        "stride": str(MAX_STRIDE),
        "task": "detect",
        "description": args.name,
        "author": "INUS",
        "training_data": args.data.name,
        "credit": DATA_CREDITS.get(args.data.name.lower(), "see the model card"),
        "nms_iou": str(NMS_IOU),
    }
    export_onnx(net, path, height, width, metadata)
    _, val_split = resolve_data(args.data)
    detector = YoloDetector(YoloConfig(model=path, score_threshold=MIN_THRESHOLD, threads=args.threads), name=path.stem)
    tallies = run_detector(detector, load(val_split), score_floor=MIN_THRESHOLD)
    best, q = best_threshold(tallies, minimum=MIN_THRESHOLD)
    threshold = math.floor(best * 1e4) / 1e4
    set_metadata(path, {"score_threshold": f"{threshold:.4f}"})
    result = summarise(tallies, threshold)
    result.update(model=str(path), size_bytes=path.stat().st_size, split="val")
    (args.out / "metrics.json").write_text(json.dumps(result, indent=2))
    logger.info(
        "val at threshold %.4f (best Q %.4f): %s", threshold, q, {k: result[k] for k in ("CM", "CR", "Q", "mAP50")}
    )
    return result
