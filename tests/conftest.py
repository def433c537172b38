"""Shared fixtures and hypothesis strategies: postures drawn over the whole workspace."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

import kinverify as kv
from kinverify.cli import app
from kinverify.device_file import device_file_text
from kinverify.joint_cutter import JointCutter

settings.register_profile("default", max_examples=300, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("default")

app.SILENCE_WARNINGS = False   # a warning a command raises fails its test (filterwarnings)

GEOMETRY = kv.default_geometry()


@pytest.fixture
def g() -> kv.DeviceGeometry:
    return GEOMETRY


def lengths_in_stroke(g: kv.DeviceGeometry = GEOMETRY) -> st.SearchStrategy[tuple[float, float]]:
    """Actuator lengths (r1, r2), mm, anywhere in the stroke rectangle, limits included."""
    return st.tuples(st.floats(g.r1_min, g.r1_max), st.floats(g.r2_min, g.r2_max))


def counts_in_stroke(g: kv.DeviceGeometry = GEOMETRY) -> st.SearchStrategy[tuple[float, float]]:
    """Encoder counts that keep both actuators inside their strokes."""
    lo1, hi1 = sorted(((g.r1_min - g.r1_home) / g.kappa1, (g.r1_max - g.r1_home) / g.kappa1))
    lo2, hi2 = sorted(((g.r2_min - g.r2_home) / g.kappa2, (g.r2_max - g.r2_home) / g.kappa2))
    return st.tuples(st.floats(lo1, hi1), st.floats(lo2, hi2))


def workspace_angles(g: kv.DeviceGeometry = GEOMETRY) -> st.SearchStrategy[tuple[float, float]]:
    """Joint angles (rad) of postures inside the strokes."""
    return lengths_in_stroke(g).map(lambda r: tuple(float(a) for a in
                                                   kv.angles_from_lengths(g, *r)))


def random_lengths(n: int, seed: int = 0, g: kv.DeviceGeometry = GEOMETRY):
    rng = np.random.default_rng(seed)
    return rng.uniform(g.r1_min, g.r1_max, n), rng.uniform(g.r2_min, g.r2_max, n)


def toml_of(g: kv.DeviceGeometry) -> str:
    """Device-file text of a geometry (as the joint cutter's device file writes it)."""
    return device_file_text(JointCutter(g))
