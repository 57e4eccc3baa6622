"""Response models of the base-layer routes."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from services.backend.api.common import StrictModel


class Basemap(StrictModel):
    """One served tile set."""

    id: str = Field(title="Layer id (from the file name)")
    name: str = Field(title="Name (from the file's metadata, else its name)")
    kind: Literal["raster", "vector"] = Field(title="raster (images) or vector (Mapbox Vector Tiles)")
    source: Literal["mbtiles", "pmtiles", "geotiff"] = Field(title="File format")
    tile_format: str = Field(title="png, jpg, webp, avif or pbf")
    min_zoom: int = Field(ge=0, le=24, title="Lowest zoom with tiles")
    max_zoom: int = Field(ge=0, le=24, title="Highest zoom with tiles (shown magnified beyond)")
    bounds: tuple[float, float, float, float] = Field(title="west, south, east, north (deg, WGS84)")
    attribution: str = Field(title="Attribution text")
    vector_layers: list[str] = Field(title="Layer names inside vector tiles")
    tiles: str = Field(title="Tile URL template ({z}/{x}/{y}, y from the north)")
    version: str = Field(title="Changes when the file does")


class BasemapProblem(StrictModel):
    """A file of the folders that is not served."""

    file: str = Field(title="File name")
    error: str = Field(title="Why it is not served")


class BasemapPage(StrictModel):
    """Every tile set, and the files refused."""

    items: list[Basemap] = Field(title="Served tile sets")
    problems: list[BasemapProblem] = Field(title="Files found but not served")
