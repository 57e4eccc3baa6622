"""Fixtures of the evaluation tests: the USV fusion tests' simulated harbour pair."""

from tests.unit.usv_fusion.conftest import calm_pair

__all__ = ["calm_pair"]
