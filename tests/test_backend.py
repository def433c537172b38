"""The compiled backend (numba) against the numpy reference, and the backend's settings."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import kinverify as kv
from conftest import GEOMETRY
from kinverify import backend
from kinverify.errors import InvalidInputError
from kinverify.joint_cutter.mechanism import JointCutter

pytest.importorskip("numba")

N = 300_001  # above COMPILED_FROM and two threads' worth, odd so the chunks differ in length


@pytest.fixture
def restore_backend():
    before = backend.settings()
    yield
    backend.use(before.backend, threads=before.threads)


def _counts(rng: np.random.Generator, n: int, *, non_finite: bool = False
            ) -> tuple[np.ndarray, np.ndarray]:
    """Counts over the whole stroke rectangle and 25 % beyond it (out-of-stroke postures); with
    ``non_finite``, a few NaN and infinite ones (which the seam masks; the functions refuse)."""
    e1, e2 = rng.uniform(-15_000, 15_000, n), rng.uniform(-15_000, 15_000, n)
    if non_finite:
        e1[:3] = [np.nan, np.inf, -np.inf]
    return e1, e2


def _points(rng: np.random.Generator, n: int, *, non_finite: bool = False
            ) -> tuple[np.ndarray, np.ndarray]:
    """Targets over a box that holds the whole reachable area and points beyond reach, and the
    origin O itself."""
    x, z = rng.uniform(-50.0, 350.0, n), rng.uniform(-50.0, 350.0, n)
    x[0] = z[0] = 0.0
    if non_finite:
        x[1] = np.nan
    return x, z


def _both(function, *args, **kwargs):
    """``function(*args, **kwargs)`` under the numpy backend and under numba on two threads."""
    backend.use("numpy")
    reference = function(*args, **kwargs)
    backend.use("numba", threads=2)
    compiled = function(*args, **kwargs)
    return reference, compiled


def _assert_agree(reference, compiled, atol: float) -> None:
    for r, c in zip(reference, compiled, strict=True):
        r, c = np.asarray(r), np.asarray(c)
        assert r.shape == c.shape
        np.testing.assert_array_equal(np.isnan(r), np.isnan(c))
        assert np.nanmax(np.abs(r - c)) <= atol
        # the same operations in the same order: the same bits, not merely close ones
        np.testing.assert_array_equal(r, c)


def test_fk_compiled_matches_numpy_over_the_workspace(restore_backend):
    e1, e2 = _counts(np.random.default_rng(1), N)
    reference, compiled = _both(kv.centre_from_counts, GEOMETRY, e1, e2, on_invalid="nan")
    valid = np.isfinite(reference[0])
    assert 0.3 < valid.mean() < 0.9, "the draw covers valid and invalid postures"
    _assert_agree(reference, compiled, atol=1e-9)


def test_ik_compiled_matches_numpy_over_the_workspace(restore_backend):
    x, z = _points(np.random.default_rng(2), N)
    reference, compiled = _both(kv.counts_from_centre, GEOMETRY, x, z, on_invalid="nan")
    valid = np.isfinite(reference[0])
    assert 0.05 < valid.mean() < 0.95
    _assert_agree(reference, compiled, atol=1e-6)


def test_round_trip_on_the_compiled_backend(restore_backend):
    e1, e2 = _counts(np.random.default_rng(3), N)
    backend.use("numba")
    x, z = kv.centre_from_counts(GEOMETRY, e1, e2, on_invalid="nan")
    ok = np.isfinite(x)
    b1, b2 = kv.counts_from_centre(GEOMETRY, x[ok], z[ok])
    np.testing.assert_allclose(b1, e1[ok], atol=1e-6)
    np.testing.assert_allclose(b2, e2[ok], atol=1e-6)


@pytest.mark.parametrize("shape", [(N,), (601, 500)])
def test_mechanism_seam_compiled_matches_numpy(restore_backend, shape):
    rng = np.random.default_rng(4)
    mechanism = JointCutter(GEOMETRY)
    e1, e2 = _counts(rng, int(np.prod(shape)), non_finite=True)
    q = np.stack([e1, e2], axis=-1).reshape(*shape, 2)
    reference, compiled = _both(mechanism.forward, q)
    _assert_agree(reference[:1], compiled[:1], atol=1e-9)
    np.testing.assert_array_equal(reference[1], compiled[1])
    size = int(np.prod(shape))
    points = np.stack(_points(rng, size, non_finite=True), axis=-1).reshape(*shape, 2)
    reference, compiled = _both(mechanism.inverse, points)
    _assert_agree(reference[:1], compiled[:1], atol=1e-6)
    np.testing.assert_array_equal(reference[1], compiled[1])


def test_compiled_backend_raises_the_numpy_error(restore_backend):
    e1 = np.zeros(N)
    e1[123_456] = 20_000.0  # out of stroke
    backend.use("numba")
    with pytest.raises(kv.StrokeLimitError, match=r"element \(123456,\) \(1 of 300001 invalid\)"):
        kv.centre_from_counts(GEOMETRY, e1, np.zeros(N))


def test_threads_give_the_bits_of_one_thread(restore_backend):
    e1, e2 = _counts(np.random.default_rng(5), N)
    backend.use("numba", threads=1)
    one = kv.centre_from_counts(GEOMETRY, e1, e2, on_invalid="nan")
    backend.use("numba", threads=3)
    three = kv.centre_from_counts(GEOMETRY, e1, e2, on_invalid="nan")
    _assert_agree(one, three, atol=0.0)


def test_auto_keeps_small_batches_on_numpy(restore_backend):
    backend.use("auto")
    assert backend.compiled("kinverify.joint_cutter._compiled", backend.COMPILED_FROM - 1) is None
    assert backend.compiled("kinverify.joint_cutter._compiled", backend.COMPILED_FROM) is not None
    backend.use("numpy")
    assert backend.compiled("kinverify.joint_cutter._compiled", 10**9) is None


@pytest.mark.parametrize(("backend_name", "threads", "message"), [
    ("fortran", 2, "backend must be one of auto, numpy, numba, got 'fortran'"),
    ("numba", 0, "threads must be a whole number from 1 to 1024, got 0"),
    ("numba", True, "threads must be a whole number from 1 to 1024, got True"),
])
def test_use_refuses_bad_settings(restore_backend, backend_name, threads, message):
    with pytest.raises(InvalidInputError, match=message):
        backend.use(backend_name, threads=threads)


def _python(code: str, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ, **env}, check=False, timeout=300)


def test_environment_chooses_and_is_checked(tmp_path):
    code = ("import kinverify.backend as b; s = b.settings(); print(s.backend, s.threads)")
    assert _python(code, {"KINVERIFY_BACKEND": "NumPy", "KINVERIFY_THREADS": "3"}
                   ).stdout.split() == ["numpy", "3"]
    bad = _python(code, {"KINVERIFY_THREADS": "many"})
    assert "KINVERIFY_THREADS must be a whole number from 1 to 1024, got 'many'" in bad.stderr


def test_small_batches_never_import_numba():
    code = ("import sys, kinverify as kv; g = kv.default_geometry(); "
            "x, z = kv.centre_from_counts(g, [0.0] * 1000, [0.0] * 1000); "
            "kv.counts_from_centre(g, x, z); print('numba' in sys.modules)")
    assert _python(code, {"KINVERIFY_BACKEND": "auto"}).stdout.strip() == "False"


def test_machine_code_is_cached_between_processes(tmp_path):
    """The first process compiles and writes the cache; the next one only loads it."""
    code = ("import json, numpy as np, kinverify as kv; from kinverify import backend; "
            "from kinverify.joint_cutter import _compiled as c; backend.use('numba'); "
            "kv.centre_from_counts(kv.default_geometry(), np.zeros(10), np.zeros(10)); "
            "s = c._centre_from_counts.stats; "
            "print(json.dumps([sum(s.cache_hits.values()), sum(s.cache_misses.values())]))")
    env = {"XDG_CACHE_HOME": str(tmp_path)}
    first = json.loads(_python(code, env).stdout)
    second = json.loads(_python(code, env).stdout)
    assert first == [0, 1]
    assert second == [1, 0]
    folders = list((tmp_path / "kinverify" / "numba").iterdir())
    assert len(folders) == 1 and len(folders[0].name) == 16  # named for the kernels' source
    assert any(p.suffix == ".nbi" for p in folders[0].rglob("*"))


def test_one_parameter_vector_per_point_compiled_matches_numpy(restore_backend):
    """The Monte Carlo's case: each trial's constants derived inside the compiled loop."""
    rng = np.random.default_rng(6)
    mechanism = JointCutter(GEOMETRY)
    n = 50_000
    nominal = mechanism.parameters.to_vector()
    values = nominal * (1.0 + 1e-3 * rng.standard_normal((n, len(nominal))))
    values[:, 8:] = rng.normal(0.0, 5.0, (n, 2))               # encoder offsets, counts
    values[7] = nominal * np.array([1, 1, 0, 1, 1, 1, 1, 1, 1, 1])   # L2 = 0: degenerate
    q = np.stack(_counts(rng, n, non_finite=True), axis=-1)
    for params in (values, np.asfortranarray(values)):           # the Monte Carlo's layout
        reference, compiled = _both(mechanism.forward, q, params)
        _assert_agree(reference[:1], compiled[:1], atol=1e-9)
        np.testing.assert_array_equal(reference[1], compiled[1])
        assert not compiled[1][7] and 0.3 < compiled[1].mean() < 0.9
        points = np.where(np.isfinite(reference[0]), reference[0], 100.0)
        reference, compiled = _both(mechanism.inverse, points, params)
        _assert_agree(reference[:1], compiled[:1], atol=1e-6)
        np.testing.assert_array_equal(reference[1], compiled[1])


def test_use_overrides_a_bad_environment(monkeypatch, restore_backend):
    monkeypatch.setenv("KINVERIFY_BACKEND", "cuda")
    monkeypatch.setenv("KINVERIFY_THREADS", "1_000")
    monkeypatch.setattr(backend, "_settings", None)
    with pytest.raises(InvalidInputError, match=r"KINVERIFY_BACKEND must be one of .*'cuda'"):
        backend.settings()
    assert backend.use("numpy", threads=2) == backend.Settings("numpy", 2)
    assert backend.settings() == backend.Settings("numpy", 2)
    monkeypatch.setenv("KINVERIFY_BACKEND", "auto")
    monkeypatch.setattr(backend, "_settings", None)
    with pytest.raises(InvalidInputError, match="THREADS must be a whole number from 1 to 1024"):
        backend.settings()   # '1_000': ASCII digits only, as every number kinverify reads


@pytest.mark.parametrize("make", [
    lambda: kv.FiveBar(a1=(0, 0), a2=(100, 0), proximal=(120, 120), distal=(150, 150)),
    lambda: kv.FiveBar(a1=(-10, 5), a2=(110, -3), proximal=(130, 115), distal=(160, 145),
                       working_mode=-1, leg_modes=(-1, 1), offsets=(0.1, -0.05)),
    lambda: kv.FiveBar(a1=(0, 0), a2=(100, 0), proximal=(120, 120), distal=(150, 150),
                       stroke=((0.0, np.pi), (0.0, np.pi))),
])
def test_five_bar_compiled_matches_numpy(restore_backend, make):
    """The five-bar's seam compiled: its trigonometry is the C library's, numpy's may differ
    in the last bit, so the backends agree to 1e-9 mm and rad, and on every validity flag."""
    fb = make()
    rng = np.random.default_rng(7)
    q = rng.uniform(-np.pi, np.pi, (60_000, 2))
    q[0] = [np.nan, 0.0]
    reference, compiled = _both(fb.forward, q)
    np.testing.assert_array_equal(reference[1], compiled[1])
    assert 0.05 < compiled[1].mean() < 0.95
    np.testing.assert_allclose(compiled[0], reference[0], atol=1e-9, equal_nan=True)
    points = np.where(reference[1][:, None], reference[0], rng.uniform(-100, 200, q.shape))
    reference, compiled = _both(fb.inverse, points)
    np.testing.assert_array_equal(reference[1], compiled[1])
    np.testing.assert_allclose(compiled[0], reference[0], atol=1e-9, equal_nan=True)
    params = fb.parameters.to_vector() + rng.normal(0.0, 0.01, (len(q), 10))
    reference, compiled = _both(fb.forward, q, params)   # the Monte Carlo's case
    np.testing.assert_array_equal(reference[1], compiled[1])
    np.testing.assert_allclose(compiled[0], reference[0], atol=1e-9, equal_nan=True)
