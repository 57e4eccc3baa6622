"""Simulated harbour: sea, buoys, boats, vessels, a quay and two USVs with ray-cast rotating LiDARs."""

from services.sim.harbour.config import HarbourConfig, LidarConfig, LidarModel, SeaConfig, SeaState
from services.sim.harbour.export import ExportSummary, export_scans
from services.sim.harbour.pairs import generate_pair
from services.sim.harbour.records import POINT_BINS, ObjectTruth, Pose, Scan, ScanPair, point_bin
from services.sim.harbour.world import HarbourWorld

__all__ = [
    "POINT_BINS",
    "ExportSummary",
    "HarbourConfig",
    "HarbourWorld",
    "LidarConfig",
    "LidarModel",
    "ObjectTruth",
    "Pose",
    "Scan",
    "ScanPair",
    "SeaConfig",
    "SeaState",
    "export_scans",
    "generate_pair",
    "point_bin",
]
