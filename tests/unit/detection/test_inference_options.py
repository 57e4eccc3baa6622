"""The onnxruntime options every model runs with: the threads asked for and a pool that does not spin."""

from __future__ import annotations

from shared.inference import session_options


def test_threads_are_set_when_given_and_the_pool_sleeps_between_runs() -> None:
    given = session_options(2)
    assert (given.intra_op_num_threads, given.inter_op_num_threads) == (2, 1)
    assert given.get_session_config_entry("session.intra_op.allow_spinning") == "0"
    default = session_options()
    assert default.intra_op_num_threads == 0  # onnxruntime's own choice: one per core
    assert default.get_session_config_entry("session.intra_op.allow_spinning") == "0"
