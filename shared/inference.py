"""onnxruntime session options every model of the platform runs with (detection, tracking, USV fusion)."""

from __future__ import annotations

import onnxruntime as ort


def session_options(threads: int | None = None) -> ort.SessionOptions:
    """Options with ``threads`` intra-op threads (None: onnxruntime's default, one per core) and one inter-op.

    Between runs the pool's threads sleep instead of spinning: on the few cores a site shares between all its
    services, a spinning pool takes the CPU that the cameras, tracking and localization are waiting for.
    """
    options = ort.SessionOptions()
    if threads:
        options.intra_op_num_threads = threads
        options.inter_op_num_threads = 1
    options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    return options
