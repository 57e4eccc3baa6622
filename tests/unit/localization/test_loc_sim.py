"""The issue's accuracy goals on the simulated world, through the service's fix building (short runs of the
measurements in bench/localization.py; the bench runs them longer)."""

from __future__ import annotations

from bench.localization import measure_sim_anchor_error, measure_sim_noise, measure_sim_round_trip


def test_noiseless_round_trip_on_the_terrain_within_1_cm_down_to_10_deg() -> None:
    result = measure_sim_round_trip(n_frames=4, step=97)
    assert result["sim_round_trip_fixes"] > 50
    assert result["sim_round_trip_max_error_m"] < 0.01


def test_the_contact_point_beats_centroid_and_bottom_for_people_and_vehicles() -> None:
    r = measure_sim_anchor_error(n_frames=12, step=53)
    for label in ("person", "vehicle"):
        contact = r[f"sim_anchor_contact_{label}_median_m"]
        assert contact < r[f"sim_anchor_centroid_{label}_median_m"]
        assert contact < r[f"sim_anchor_bottom_{label}_median_m"]
    assert r["sim_anchor_contact_person_median_m"] < 0.15 and r["sim_anchor_contact_vehicle_median_m"] < 0.6


def test_realistic_noise_median_error_and_ce90_calibration() -> None:
    r = measure_sim_noise(n_frames=150, step=40)
    assert r["sim_noise_fixes"] > 80
    assert r["sim_noise_median_error_m"] <= 3.0
    assert 0.83 <= r["sim_noise_all_ce90_coverage"] <= 0.97  # 90 % ± 5 % in the bench; ± 7 % for this short run
