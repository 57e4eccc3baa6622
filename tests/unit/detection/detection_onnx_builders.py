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
