"""Pausing Python's cyclic garbage collector while a file's samples are built.

Reading an hour of telemetry builds a few million small objects that all stay alive (the samples); each
collection would walk all of them again, for nothing: the readers make no reference cycles worth
collecting, and reference counting still frees everything else at once. Paused, the readers take about
half the time. Nested and concurrent pauses are counted; the collector runs again when the last ends,
if it was running when the first began, with what was built meanwhile already counted old (``_age_all``).
"""

from __future__ import annotations

import gc
import threading
from collections.abc import Iterator
from contextlib import contextmanager


class _Pauses:
    """How many pauses are open, and whether the collector ran before the first."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.depth = 0
        self.was_enabled = False


_PAUSES = _Pauses()


@contextmanager
def gc_paused() -> Iterator[None]:
    """Run the body with the cyclic collector off (see the module docstring)."""
    state = _PAUSES
    with state.lock:
        if state.depth == 0:
            state.was_enabled = gc.isenabled()
            gc.disable()
        state.depth += 1
    try:
        yield
    finally:
        with state.lock:
            state.depth -= 1
            if state.depth == 0 and state.was_enabled:
                _age_all()
                gc.enable()


def _age_all() -> None:
    """Move every tracked object to the oldest generation, without a collection.

    Documented as such: ``freeze`` moves them all to the permanent generation (and resets the young
    generation's count), ``unfreeze`` puts them back into the oldest. Otherwise the first allocation after
    the pause would scan everything built meanwhile, all of it still young, at once. Not done when the
    process has frozen objects of its own (a server freezing its heap before forking): those stay frozen.
    """
    if gc.get_freeze_count() == 0:
        gc.freeze()
        gc.unfreeze()
