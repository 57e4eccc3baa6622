"""The platform's object classes and the mapping of dataset class names onto them."""

from __future__ import annotations

import logging
import re
from collections.abc import Mapping

logger = logging.getLogger(__name__)

PERSON = "person"
VEHICLE = "vehicle"
PLATFORM_CLASSES: tuple[str, ...] = (PERSON, VEHICLE)
IGNORE = "__ignore__"
"""A region that is neither an object nor background: detections inside it are not counted."""

DEFAULT_ALIASES: dict[str, str] = {
    # persons
    "person": PERSON,
    "persons": PERSON,
    "people": PERSON,
    "pedestrian": PERSON,
    "human": PERSON,
    # motor vehicles
    "vehicle": VEHICLE,
    "car": VEHICLE,
    "van": VEHICLE,
    "truck": VEHICLE,
    "bus": VEHICLE,
    "motor": VEHICLE,
    "motorbike": VEHICLE,
    "motorcycle": VEHICLE,
    "tricycle": VEHICLE,
    "awningtricycle": VEHICLE,
    "othervehicle": VEHICLE,
    # regions to ignore
    "dontcare": IGNORE,
    "ignoredregions": IGNORE,
    "ignored": IGNORE,
}
"""Normalised dataset class name -> platform class (or IGNORE). Names not listed are dropped."""

_NON_ALNUM = re.compile(r"[^a-z0-9]")


def normalise_name(name: str) -> str:
    """Lower-case a class name and strip everything but letters and digits (``Other Vehicle`` -> ``othervehicle``)."""
    return _NON_ALNUM.sub("", name.lower())


class ClassMap:
    """Maps dataset class names to platform classes: the default aliases, overridden by ``overrides``.

    Keys are normalised like the defaults; a value of None drops the class, IGNORE makes it an ignore region.
    """

    def __init__(self, overrides: Mapping[str, str | None] | None = None) -> None:
        self._table: dict[str, str | None] = dict(DEFAULT_ALIASES)
        for name, target in (overrides or {}).items():
            if target is not None and target != IGNORE and target not in PLATFORM_CLASSES:
                raise ValueError(f"class map target {target!r} is not one of {PLATFORM_CLASSES} or IGNORE")
            self._table[normalise_name(name)] = target

    def __call__(self, name: str) -> str | None:
        """Platform class (or IGNORE) for ``name``, or None when the platform has no such class."""
        return self._table.get(normalise_name(name))
