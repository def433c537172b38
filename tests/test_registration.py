"""Registration: synthetic campaigns with a known rotation, offset, scale and noise."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kinverify.errors import DegenerateRegistrationError, InvalidInputError
from kinverify.verification.registration import register


def _truth(rng, n=40, angles=(0.8, -0.5, 1.7), t=(1.5, -2.0, 0.7), s=1.0, noise=0.0):
    rot = Rotation.from_euler("xyz", angles, degrees=True)
    p = rng.uniform(-60, 60, (n, 3))
    q = s * rot.apply(p) + np.array(t) + rng.normal(0, noise, (n, 3)) if noise else \
        s * rot.apply(p) + np.array(t)
    return p, q, rot


def test_exact_recovery_without_noise():
    rng = np.random.default_rng(11)
    for _ in range(5):
        angles = rng.uniform(-20, 20, 3)
        t = rng.uniform(-50, 50, 3)
        p, q, rot = _truth(rng, angles=angles, t=t)
        r = register(p, q)
        assert np.abs(r.rotation - rot.as_matrix()).max() < 1e-12
        assert np.abs(r.translation - t).max() < 1e-9
        assert r.rotation_deg == pytest.approx(list(angles), abs=1e-9)
        assert r.after.max() < 1e-9 and r.success


def test_recovery_within_the_noise():
    rng = np.random.default_rng(12)
    sigma = 0.02
    p, q, _ = _truth(rng, n=60, noise=sigma)
    r = register(p, q)
    truth = dict(zip(("rx", "ry", "rz", "tx", "ty", "tz"), (0.8, -0.5, 1.7, 1.5, -2.0, 0.7),
                     strict=True))
    for k, v in truth.items():
        assert abs(r.parameters[k] - v) < 4 * r.standard_errors[k], k
    rms = np.sqrt(np.mean(r.after**2))
    assert rms == pytest.approx(sigma * np.sqrt(3 * (60 * 3 - 6) / (60 * 3)), rel=0.15)


def test_scale_is_fitted_only_when_asked():
    rng = np.random.default_rng(13)
    p, q, _ = _truth(rng, s=1.002)
    assert register(p, q, scale=True).scale == pytest.approx(1.002, abs=1e-12)
    fixed = register(p, q)
    assert fixed.scale == 1.0 and "scale" in fixed.locked and fixed.after.max() > 0.05


def test_locked_degrees_of_freedom():
    rng = np.random.default_rng(14)
    p, q, _ = _truth(rng, angles=(0.0, 0.0, 2.5), t=(1.0, 2.0, 0.0))
    r = register(p, q, lock=("rx", "ry", "tz"))
    assert (r.parameters["rx"], r.parameters["ry"], r.parameters["tz"]) == (0.0, 0.0, 0.0)
    assert r.parameters["rz"] == pytest.approx(2.5, abs=1e-9)
    assert r.after.max() < 1e-9 and "rx" not in r.standard_errors
    # locking a DOF the data need leaves a residual
    p2, q2, _ = _truth(rng, angles=(1.0, 0.0, 0.0))
    assert register(p2, q2, lock=("rx",)).after.max() > 0.1


def test_angle_axis_inverse_and_share():
    rng = np.random.default_rng(15)
    p, q, rot = _truth(rng)
    r = register(p, q)
    angle, axis = r.angle_axis
    rv = rot.as_rotvec()
    assert angle == pytest.approx(np.degrees(np.linalg.norm(rv)), rel=1e-9)
    assert axis == pytest.approx(list(rv / np.linalg.norm(rv)), abs=1e-9)
    assert np.abs(r.measured2nominal(r.nominal2measured(p)) - p).max() < 1e-9
    assert r.explained_share == pytest.approx(1.0, abs=1e-12)


def test_planar_nominal_points_suffice_collinear_do_not():
    rng = np.random.default_rng(16)
    p, q, _ = _truth(rng)
    p[:, 1] = 0.0  # all nominal points in one plane, as in the paper's campaign
    q = Rotation.from_euler("z", 1.0, degrees=True).apply(p) + np.array([0.1, 0.2, 0.3])
    assert register(p, q).parameters["rz"] == pytest.approx(1.0, abs=1e-9)
    line = np.outer(np.arange(6.0), [1.0, 2.0, 0.5])
    with pytest.raises(DegenerateRegistrationError, match="are collinear"):
        register(line, line + 1.0)
    assert register(line, line + 1.0, lock=("rx", "ry", "rz")).translation == \
        pytest.approx([1.0, 1.0, 1.0])
    with pytest.raises(InvalidInputError, match="unknown degree of freedom 'rq'"):
        register(p, q, lock=("rq",))
    with pytest.raises(InvalidInputError, match="differ in shape"):
        register(p, q[:-1])


def test_covariance_matches_the_spread_of_repeated_fits():
    """The reported covariance (sigma^2 (J^T J)^-1, degrees and mm) against the sample
    covariance of the estimates over many noisy repetitions of one campaign."""
    rng = np.random.default_rng(21)
    sigma = 0.05
    p, q0, _ = _truth(rng, n=12)
    first = register(p, q0 + rng.normal(0, sigma, q0.shape), lock=("ry",))
    assert first.covariance_names == ("rx", "rz", "tx", "ty", "tz")
    cov = first.covariance
    assert np.allclose(cov, cov.T) and np.linalg.eigvalsh(cov).min() > 0
    assert np.sqrt(np.diag(cov)) == pytest.approx([first.standard_errors[d] for d in
                                                   first.covariance_names], rel=1e-12)
    estimates = []
    for _ in range(400):
        r = register(p, q0 + rng.normal(0, sigma, q0.shape), lock=("ry",))
        estimates.append([r.parameters[d] for d in r.covariance_names])
    sample = np.cov(np.array(estimates).T)
    # the reported one is sigma-hat^2 based: compare with the true sigma's by rescaling
    expected = cov * sigma**2 / (np.sum(first.residuals**2) / first.dof)
    np.testing.assert_allclose(np.diag(sample), np.diag(expected), rtol=0.2)
    corr = sample / np.sqrt(np.outer(np.diag(sample), np.diag(sample)))
    corr_e = expected / np.sqrt(np.outer(np.diag(expected), np.diag(expected)))
    np.testing.assert_allclose(corr, corr_e, atol=0.15)
    doc = first.as_dict()["covariance"]
    assert doc["names"] == list(first.covariance_names) and len(doc["matrix"]) == 5


def test_umeyama_1991_example_with_locked_rotations_and_scale():
    """Umeyama (1991), section IV: x = (0,0), (1,0), (0,2) onto y = (0,0), (-1,0), (0,2)
    gives R = [[0.832, 0.555], [-0.555, 0.832]], c = 0.721, t = (-0.800, 0.400): in 3-D
    (z = 0) with rx, ry locked and the scale free, the same, and the scale positive."""
    p = np.array([[0.0, 0, 0], [1, 0, 0], [0, 2, 0]])
    q = np.array([[0.0, 0, 0], [-1, 0, 0], [0, 2, 0]])
    r = register(p, q, scale=True, lock=("rx", "ry"))
    assert r.scale == pytest.approx(0.7211, abs=1e-4) and r.scale > 0
    assert r.rotation[:2, :2] == pytest.approx(np.array([[0.8321, 0.5547], [-0.5547, 0.8321]]),
                                               abs=1e-4)
    assert r.translation == pytest.approx([-0.8, 0.4, 0.0], abs=1e-4)
    assert r.parameters["rz"] == pytest.approx(np.degrees(np.arctan2(-0.5547, 0.8321)), abs=1e-2)


@pytest.mark.parametrize("seed", range(6))
def test_a_locked_fit_finds_the_global_optimum(seed):
    """A large rotation about z with rx (or ry) locked far from its free value: the fit is the
    global optimum, checked against a brute-force search over the free angles (for each
    rotation the rest in closed form), and no local minimum survives."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    p = rng.uniform(-100, 100, (15, 3))
    true = Rotation.from_euler("xyz", rng.uniform(-3, 3, 3)).as_matrix()
    q = 1.02 * p @ true.T + rng.uniform(-50, 50, 3) + rng.normal(0, 0.05, p.shape)
    lock = ("rx",) if seed % 2 else ("ry",)
    r = register(p, q, scale=True, lock=lock)
    sse = float(np.sum(r.residuals**2))
    free = [d for d in ("rx", "ry", "rz") if d not in lock]
    best = np.inf
    grid = np.radians(np.arange(-180, 180, 2.0))
    for a in grid:                    # brute force: the free angles on a 2-degree grid
        for b in grid:
            angles = dict(zip(free, (a, b), strict=True))
            rot = Rotation.from_euler("xyz", [angles.get(d, 0.0) for d in ("rx", "ry", "rz")])
            m = rot.as_matrix()
            pr = p @ m.T
            pc, qc = pr - pr.mean(0), q - q.mean(0)
            s = float(np.sum(pc * qc) / np.sum(pc**2))
            if s > 0:
                best = min(best, float(np.sum((qc - s * pc) ** 2)))
    assert sse <= best * (1 + 1e-9) and r.scale > 0
    # and the optimum is a stationary point of the full least-squares problem
    def full(x):
        angles = dict(zip(free, x[:2], strict=True))
        rot = Rotation.from_euler("xyz", [angles.get(d, 0.0) for d in ("rx", "ry", "rz")])
        return float(np.sum((q - (x[2] * p @ rot.as_matrix().T + x[3:])) ** 2))
    x = np.array([np.radians(r.parameters[d]) for d in free] + [r.scale, *r.translation])
    for k in range(len(x)):
        h = np.zeros(len(x))
        h[k] = 1e-6
        tol = 1e-12 * full(x)
        assert full(x + h) >= full(x) - tol and full(x - h) >= full(x) - tol
