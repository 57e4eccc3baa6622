"""Configuration of the simulated camera world: anchor, extent, terrain and population."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

DEFAULT_ORIGIN_LAT = 38.1030
DEFAULT_ORIGIN_LON = 23.7830
DEFAULT_ORIGIN_H = 270.0
"""Tatoi airfield grassland, north of Athens (Greece); ground about 235 m above sea level, 35 m geoid."""


class WorldConfig(BaseModel):
    """Everything that, with the seed, fixes the world; the same config always builds the same world."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    seed: int = Field(7, ge=0, title="Seed of every random choice in the world")
    origin_lat: float = Field(DEFAULT_ORIGIN_LAT, ge=-80.0, le=84.0, title="Origin latitude (deg, WGS84)")
    origin_lon: float = Field(DEFAULT_ORIGIN_LON, ge=-180.0, le=180.0, title="Origin longitude (deg, WGS84)")
    origin_h: float = Field(DEFAULT_ORIGIN_H, title="Ground height at the origin above the WGS84 ellipsoid (m)")
    geoid_undulation_m: float = Field(
        35.0, ge=-120.0, le=100.0, title="Geoid undulation N (m): MSL height = ellipsoidal height - N"
    )
    half_extent_m: float = Field(400.0, ge=120.0, le=2000.0, title="Half side of the square world (m)")
    texture_resolution_m: float = Field(0.25, gt=0.02, le=2.0, title="Ground texture resolution (m/px)")
    dem_spacing_m: float = Field(5.0, gt=0.5, le=50.0, title="Height grid spacing (m)")
    relief_m: float = Field(6.0, ge=0.0, le=60.0, title="Terrain relief amplitude (m); 0 gives flat ground")
    n_people: int = Field(30, ge=0, le=500, title="Walking people")
    group_fraction: float = Field(0.3, ge=0.0, le=1.0, title="Share of walkers with a companion")
    vehicles_per_route: int = Field(4, ge=0, le=20, title="Most moving vehicles on each road lane loop")
    n_parked: int = Field(8, ge=0, le=100, title="Parked vehicles")
    n_buildings: int = Field(18, ge=0, le=200, title="Buildings")
