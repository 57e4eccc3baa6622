"""Small ONNX models for the detection tests: each outputs constants (known boxes) whatever the image."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper


def constant_model(
    path: Path,
    outputs: dict[str, np.ndarray],
    input_shape: tuple[int | str, ...] = ("batch", 3, 320, 320),
    metadata: dict[str, str] | None = None,
) -> Path:
    """Write a model whose outputs are the given arrays (leading dim 1), broadcast over the input's batch.

    Each output is ``constant + 0 * mean(images)``, so it depends on the input and carries its batch size.
    """
    nodes = [
        helper.make_node("ReduceMean", ["images"], ["m3"], axes=[1, 2, 3], keepdims=1),
        helper.make_node("Mul", ["m3", "zero"], ["z4"]),
        helper.make_node("Squeeze", ["z4", "ax3"], ["z3"]),
    ]
    inits = [
        numpy_helper.from_array(np.zeros((), np.float32), "zero"),
        numpy_helper.from_array(np.array([3], np.int64), "ax3"),
    ]
    graph_outputs = []
    for name, given in outputs.items():
        value = given.astype(np.float32)
        inits.append(numpy_helper.from_array(value, f"{name}_const"))
        zero_source = {3: "z3", 4: "z4", 5: "z4"}[value.ndim]
        if value.ndim == 5:
            nodes.append(helper.make_node("Unsqueeze", ["z4", "ax_last"], [f"{name}_z"]))
            zero_source = f"{name}_z"
            if not any(i.name == "ax_last" for i in inits):
                inits.append(numpy_helper.from_array(np.array([4], np.int64), "ax_last"))
        nodes.append(helper.make_node("Add", [f"{name}_const", zero_source], [name]))
        dims: list[int | str] = ["batch", *value.shape[1:]]
        graph_outputs.append(helper.make_tensor_value_info(name, TensorProto.FLOAT, dims))
    graph = helper.make_graph(
        nodes,
        "constant_detector",
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, list(input_shape))],
        graph_outputs,
        inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    for key, text in (metadata or {}).items():
        entry = model.metadata_props.add()
        entry.key, entry.value = key, text
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    return path


def logit(p: float) -> float:
    """Inverse sigmoid."""
    return float(np.log(p / (1 - p)))


def bright_spot_model(path: Path, size: int = 640, stride: int = 4, sigma: float = 6.0, box: float = 20.0) -> Path:
    """Write a real one-class detector (YOLOv8 layout, ``person``) that finds bright squares on a dark image.

    Pixels brighter than 0.6 (of full scale; the letterbox's grey padding is not) are blurred with a Gaussian
    of ``sigma`` px sampled every ``stride`` px; the response scores ``sigmoid(40 (response - 0.22))`` and
    only the response's local maxima (3 x 3) keep their score: a 10-30 px square gives one peak at its centre, a
    ``box`` x ``box`` box. A square shrunk under about 6 px (by the letterbox of a large frame) is missed.
    """
    half = round(3 * sigma)
    taps = np.exp(-0.5 * (np.arange(-half, half + 1) / sigma) ** 2)
    kernel = np.outer(taps, taps) / np.outer(taps, taps).sum()
    grid = (size - 1) // stride + 1
    gy, gx = np.meshgrid(np.arange(grid), np.arange(grid), indexing="ij")
    centres = np.stack([gx.ravel() * stride + 0.5, gy.ravel() * stride + 0.5])
    boxes = np.concatenate([centres, np.full((2, grid * grid), box)])[None].astype(np.float32)
    nodes = [
        helper.make_node("ReduceMean", ["images"], ["grey"], axes=[1], keepdims=1),
        helper.make_node("Sub", ["grey", "bright"], ["above"]),
        helper.make_node("Relu", ["above"], ["lit"]),
        helper.make_node("Mul", ["lit", "unit"], ["mask"]),
        helper.make_node("Conv", ["mask", "kernel"], ["response"], strides=[stride, stride], pads=[half] * 4),
        helper.make_node("Sub", ["response", "level"], ["centred"]),
        helper.make_node("Mul", ["centred", "gain"], ["logit"]),
        helper.make_node("Sigmoid", ["logit"], ["score"]),
        helper.make_node("MaxPool", ["response"], ["local"], kernel_shape=[3, 3], strides=[1, 1], pads=[1, 1, 1, 1]),
        helper.make_node("Equal", ["response", "local"], ["is_peak"]),
        helper.make_node("Cast", ["is_peak"], ["peak"], to=TensorProto.FLOAT),
        helper.make_node("Mul", ["score", "peak"], ["peaks"]),
        helper.make_node("Reshape", ["peaks", "flat"], ["scores"]),
        helper.make_node("Mul", ["scores", "zero"], ["zeros"]),
        helper.make_node("Add", ["boxes", "zeros"], ["batch_boxes"]),
        helper.make_node("Concat", ["batch_boxes", "scores"], ["output0"], axis=1),
    ]
    inits = [
        numpy_helper.from_array(np.array(0.6, np.float32), "bright"),
        numpy_helper.from_array(np.array(2.5, np.float32), "unit"),
        numpy_helper.from_array(kernel[None, None].astype(np.float32), "kernel"),
        numpy_helper.from_array(np.array(0.22, np.float32), "level"),
        numpy_helper.from_array(np.array(40.0, np.float32), "gain"),
        numpy_helper.from_array(np.array(0.0, np.float32), "zero"),
        numpy_helper.from_array(np.array([0, 1, -1], np.int64), "flat"),
        numpy_helper.from_array(boxes, "boxes"),
    ]
    graph = helper.make_graph(
        nodes,
        "bright_spot_detector",
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, ["batch", 3, size, size])],
        [helper.make_tensor_value_info("output0", TensorProto.FLOAT, ["batch", 5, grid * grid])],
        inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    for key, text in {"names": "{0: 'person'}", "score_threshold": "0.5", "nms_iou": "0.25"}.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = key, text
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    return path
