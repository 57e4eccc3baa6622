"""CoT type codes (MIL-STD-2525 atoms ``a-{affiliation}-{function}``) for objects, obstacles and assets."""

from __future__ import annotations

from shared.contracts.assets import AssetKind
from shared.contracts.common import ObjectClass
from shared.contracts.telemetry import TelemetrySource

OBJECT_FUNCTIONS: dict[ObjectClass, str] = {
    ObjectClass.PERSON: "G-U-C-I",  # ground unit, dismounted individual
    ObjectClass.VEHICLE: "G-E-V",  # ground equipment, vehicle
    ObjectClass.VESSEL: "S",  # sea surface
    ObjectClass.UNKNOWN: "G",  # ground
}
ASSET_FUNCTIONS: dict[AssetKind, str] = {
    AssetKind.UAV: "A-M-F-Q",  # air, military, fixed wing, drone (UAV)
    AssetKind.FIXED_CAMERA: "G-E-S",  # ground equipment, sensor
    AssetKind.USV: "S-X",  # sea surface, non-military vessel
}
OBSTACLE_FUNCTION = "S"
"""A USV obstacle: something on the sea surface, not classified."""

HOW_MACHINE = "m-g"
"""Machine-generated, from GNSS-referenced sensors."""
HOW_SIMULATED = "m-s"


def atom(affiliation: str, function: str) -> str:
    """A CoT atom type: ``a-{affiliation}-{function}``."""
    return f"a-{affiliation}-{function}"


def object_type(label: ObjectClass, affiliation: str) -> str:
    """The type of a detected or tracked object of one class."""
    return atom(affiliation, OBJECT_FUNCTIONS[label])


def asset_type(kind: AssetKind, affiliation: str) -> str:
    """The type of one of the platform's assets."""
    return atom(affiliation, ASSET_FUNCTIONS[kind])


def telemetry_how(source: TelemetrySource) -> str:
    """``how`` of an asset's position: simulated telemetry says so."""
    return HOW_SIMULATED if source is TelemetrySource.SIM else HOW_MACHINE
