"""bench/objects.py's scoring on hand-made cases: gating by class and distance, identity switches, fusion."""

from __future__ import annotations

import math

import numpy as np

from bench.objects import Fix, _fusion, _switches, distances

LAT, LON = 38.1, 23.78
M_PER_DEG_LAT = 111_000.0


def test_a_fix_matches_only_actors_of_its_class_within_its_gate() -> None:
    truth = [(1, "person", LAT, LON), (2, "vehicle", LAT, LON)]
    near = Fix("a", "person", LAT + 3.0 / M_PER_DEG_LAT, LON, gate_m=5.0)
    far = Fix("b", "person", LAT + 9.0 / M_PER_DEG_LAT, LON, gate_m=5.0)
    d = distances(truth, [near, far])
    assert d.shape == (2, 2)
    assert math.isclose(d[0, 0], 3.0, rel_tol=0.02)  # same class, inside the gate
    assert np.isnan(d[0, 1])  # same class, beyond its gate
    assert np.isnan(d[1]).all()  # another class is never a match
    assert distances(truth, []).shape == (2, 0)


def test_switches_count_changes_of_id_per_camera_and_fusion_needs_one_id_in_both_at_once() -> None:
    seen = [("uav1/rgb", 1.0, "a"), ("uav1/rgb", 2.0, "a"), ("uav1/rgb", 3.0, "b"), ("mast1/thermal", 2.5, "c")]
    assert _switches(seen) == 1  # a -> b on the UAV; the mast's own id is no switch
    assert _fusion(seen) == (True, False)  # both cameras within a second, under two ids
    fused = [("uav1/rgb", 1.0, "a"), ("mast1/thermal", 1.4, "a")]
    assert _fusion(fused) == (True, True)
    apart = [("uav1/rgb", 1.0, "a"), ("mast1/thermal", 5.0, "a")]
    assert _fusion(apart) == (False, False)
