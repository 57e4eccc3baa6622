"""Nesting limits for untrusted documents: JSON parsed only when shallow enough, XML trees measured without recursion.

A recursive parser or walker given 100,000 nested arrays or elements fails with RecursionError deep in its
stack (a 500); these checks refuse such documents first, in time linear in their size.
"""

from __future__ import annotations

import json
import re
from typing import Any
from xml.etree.ElementTree import Element

import numpy as np

MAX_DEPTH = 64
"""Deepest nesting accepted: a GeoJSON FeatureCollection of MultiPolygons nests 8 deep, a KML file's folders a few."""

_STRING = re.compile(rb'"[^"\\]*(?:\\.[^"\\]*)*"', re.DOTALL)
_BRACKETS = bytes(range(256)).translate(None, b"[]{}")
_STEP = np.zeros(256, dtype=np.int64)
_STEP[[ord("["), ord("{")]] = 1
_STEP[[ord("]"), ord("}")]] = -1


class TooDeep(ValueError):
    """A document nests deeper than allowed."""

    def __init__(self, limit: int) -> None:
        super().__init__(f"it nests deeper than {limit} levels")
        self.limit = limit


def json_depth(data: bytes) -> int:
    """How deep the arrays and objects of JSON text nest (brackets inside strings do not count)."""
    brackets = _STRING.sub(b"", data).translate(None, _BRACKETS)
    if not brackets:
        return 0
    return int(np.cumsum(_STEP[np.frombuffer(brackets, dtype=np.uint8)]).max())


def load_json(data: bytes, limit: int = MAX_DEPTH) -> Any:
    """Parse JSON text (UTF-8, a BOM allowed); TooDeep beyond ``limit`` levels, ValueError when invalid."""
    opening = data.count(b"[") + data.count(b"{")
    if opening > limit and json_depth(data) > limit:
        raise TooDeep(limit)
    return json.loads(data.decode("utf-8-sig"))


def check_xml_depth(root: Element, limit: int = MAX_DEPTH) -> None:
    """TooDeep when an XML tree nests more than ``limit`` elements deep (measured without recursion)."""
    level = [root]
    for _ in range(limit):
        level = [child for element in level for child in element]
        if not level:
            return
    raise TooDeep(limit)
