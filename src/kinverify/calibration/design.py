"""Postures that calibrate a mechanism best: optimal experimental design.

From a grid of candidate postures over the admissible workspace (about ``candidates`` of them,
inside the strokes with ``margin`` to spare, at commandable inputs), choose N that maximise a
criterion of the information matrix M = sum_i J_i^T J_i of the base set (the frame's six DOFs
and the mechanism parameters the candidate grid can identify, each scaled by its
uncertainty, as :mod:`.identifiability` does):

- ``D``: det M, the volume of the confidence ellipsoid (the default);
- ``A``: trace M^-1, the mean variance of the scaled estimates;
- ``E``: the smallest eigenvalue of M, the worst-determined direction.

The search is greedy (each step adds the candidate that improves the criterion most, from a
lightly regularised start), then Fedorov exchange passes (each chosen posture swapped for the
best candidate while that improves the criterion). Every step is vectorised over the
candidates: a 3x3 update of the determinant or the inverse per candidate (the matrix
determinant lemma and the Woodbury identity); for E, exact eigenvalues in the order of an
upper bound (the Rayleigh quotients of M's lowest eigenvectors) until the bound shows no other
candidate can do better. A parameter that
even a greedy D-optimal plan would determine no better than its own uncertainty is held, and
the plan chosen again for the rest, as :func:`~kinverify.calibration.calibrate` would hold it;
the final plan is then chosen for the criterion asked, with the exchange passes.

The plan reports each parameter's predicted standard error for an instrument of standard
uncertainty sigma per coordinate (linear least squares: sigma sqrt(diag M^-1), unscaled, plus
what the held parameters' tolerances do to the estimates, as :func:`calibrate` reports it) and
the predicted held-out error of the plan: the expected rms of leaving one posture out,
sqrt(mean_i sigma^2 (3 + tr(J_i M_(-i)^-1 J_i^T))) plus what the held parameters' tolerances
add at the held-out posture.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ..campaign.records import Plan
from ..errors import InvalidInputError
from ..mechanism import (
    Mechanism,
    MechanismBase,
    Parameter,
    PlanarMechanism,
    as_mechanism,
    display_unit,
)
from ..progress import Progress, Tally
from .identifiability import analyse
from .problem import (
    FRAME_DOF,
    FRAME_SCALES,
    Observations,
    Problem,
    candidate_parameters,
    default_scale,
)

__all__ = ["CRITERIA", "ROBUST_BANDS", "CalibrationDesign", "candidate_postures",
           "design_calibration"]

Array = NDArray[np.float64]
Criterion = Literal["D", "A", "E"]

#: The design criteria.
CRITERIA: tuple[Criterion, ...] = ("D", "A", "E")
#: The regularisation of the greedy start, relative to the candidates' mean information.
_RIDGE = 1e-6
#: Candidate postures stay valid with every parameter off by up to this many half-bands of
#: its tolerance (the calibration's own bounds are 10).
ROBUST_BANDS = 5.0
_ROBUST_DRAWS = 32
#: Candidates whose exact smallest eigenvalue is computed at once (the E criterion's search).
_E_CHUNK = 64


@dataclasses.dataclass(frozen=True)
class CalibrationDesign:
    """An optimal calibration plan and what it predicts.

    Attributes
    ----------
    plan : Plan
        The postures in run order (one replicate each), ready to write and measure.
    criterion : str
    value : float
        The criterion of the chosen plan (log det M for D, trace M^-1 for A, lambda_min for
        E; scaled units).
    candidates : int
        Candidate postures searched.
    base : tuple of str
        The unknowns the plan determines (frame first).
    held : dict
        Parameters held, with the reason (the gauge, the device file, --fix, or not
        identifiable at any candidate posture).
    predicted_sigma : dict
        ``{name: standard error}`` of each estimated parameter, in its unit, for
        ``instrument_sigma`` and the held parameters' tolerances.
    predicted_holdout_rms : float
        Expected held-out rms error of the calibrated device, mm.
    instrument_sigma : float
        mm per coordinate.
    poorly_determined : tuple of str
        Estimated parameters whose predicted sigma exceeds their own uncertainty.
    """

    plan: Plan
    criterion: str
    value: float
    candidates: int
    base: tuple[str, ...]
    held: dict[str, str]
    predicted_sigma: dict[str, float]
    predicted_holdout_rms: float
    instrument_sigma: float
    poorly_determined: tuple[str, ...]

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (``design --optimal --json``)."""
        return {"criterion": self.criterion, "value": self.value,
                "candidates": self.candidates, "postures": len(self.plan.point),
                "base": list(self.base), "fixed": dict(self.held),
                "predicted_sigma": dict(self.predicted_sigma),
                "predicted_holdout_rms": self.predicted_holdout_rms,
                "instrument_sigma": self.instrument_sigma,
                "poorly_determined": list(self.poorly_determined)}


def _robust(mech: MechanismBase, q: Array) -> NDArray[np.bool_]:
    """Whether each posture stays valid when the parameters are off by up to
    :data:`ROBUST_BANDS` half-bands of their tolerances: one at a time each way, and in
    :data:`_ROBUST_DRAWS` random combinations (a fixed seed: the candidates do not depend on
    the plan's)."""
    params = mech.parameters
    nominal = params.to_vector()
    half = np.array([(p.tolerance if p.tolerance_kind == "band" else p.tolerance * math.sqrt(3))
                     if p.tolerance is not None and p.tolerance > 0
                     else default_scale(p) * math.sqrt(3.0) for p in params])
    half = np.where([p.fixed or p.tolerance == 0 for p in params], 0.0, half) * ROBUST_BANDS
    gen = np.random.default_rng(0)
    trials = [nominal + s * half[k] * np.eye(len(nominal))[k] for k in range(len(nominal))
              for s in (-1.0, 1.0) if half[k] > 0]
    trials += [nominal + half * gen.uniform(-1.0, 1.0, len(nominal))
               for _ in range(_ROBUST_DRAWS)]
    ok = np.ones(len(q), dtype=bool)
    for theta in trials:
        ok &= mech.forward(q, theta)[1]
    return ok


def _planar_grid(mech: PlanarMechanism, count: int, margin: float) -> Array:
    """About ``count`` points (m, 2), device frame, on a square grid over the admissible
    region's bounding box (the planar capability)."""
    outline = mech.admissible_region(margin)
    lo, hi = outline.min(axis=0), outline.max(axis=0)
    # the region fills part of its bounding box: grid the box finely enough for ``count``
    box = float(np.prod(hi - lo))
    x, y = outline[:, 0], outline[:, 1]
    area = 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
    step = math.sqrt(max(area, 1e-12) / count) if area > 0 else math.sqrt(box / count)
    gx = np.arange(lo[0] + step / 2, hi[0], step)
    gy = np.arange(lo[1] + step / 2, hi[1], step)
    return np.stack(np.meshgrid(gx, gy, indexing="ij"), axis=-1).reshape(-1, 2)


def _input_grid(mech: MechanismBase, count: int, margin: float) -> Array:
    """The points (m, n_out), device frame, of about ``count`` postures on a grid over the input
    box shrunk by ``margin`` (input units) at each end (a mechanism without the planar
    capability: :meth:`~kinverify.mechanism.MechanismBase.input_grid`)."""
    placed, ok = mech.forward(mech.command(mech.input_grid(count, margin)))
    return placed[ok]


def candidate_postures(mech: Mechanism, count: int = 2000, *, margin: float = 5.0
                       ) -> tuple[Array, Array]:
    """About ``count`` postures on a grid over the admissible workspace, each one the device
    can take even with its parameters off by up to :data:`ROBUST_BANDS` tolerances (an
    optimal plan likes the workspace's edge, where a posture the nominal device can take the
    real one may not).

    Returns
    -------
    inputs : ndarray, shape (m, 2)
        Commandable inputs (:meth:`~kinverify.mechanism.MechanismBase.command`).
    points : ndarray, shape (m, 2)
        Where they put the point, mm, device frame (nominal parameters).
    """
    mech = as_mechanism(mech)
    grid = (_planar_grid(mech, count, margin) if isinstance(mech, PlanarMechanism) else
            _input_grid(mech, count, margin))
    inside = mech.admissible(grid, margin)
    q, placed, ok = mech.commands_for(grid[inside])
    q, placed = q[ok], placed[ok]
    keep = _robust(mech, q)
    return q[keep], placed[keep]


def _in_unit(value: float, unit: str) -> str:
    name, factor = display_unit(unit)
    return f"{value * factor:.3g} {name}"


def _information(rows: Array) -> Array:
    """M of postures' scaled Jacobian blocks (k, 3, p)."""
    return np.einsum("kip,kiq->pq", rows, rows)


def _best_e(minfo: Array, blocks: Array, available: NDArray[np.bool_]) -> int:
    """The available candidate whose block most raises lambda_min(M + J^T J), exactly, by
    branch and bound: for any unit vector v, lambda_min <= v^T (M + J^T J) v, so the lowest
    eigenvectors of M bound every candidate from above; exact eigenvalues are computed in
    order of that bound until the best found beats the next bound."""
    lam, vec = np.linalg.eigh(minfo)
    k = min(4, len(lam))
    proj = blocks @ vec[:, :k]                                   # (m, 3, k)
    bound = np.min(lam[:k] + np.einsum("mik,mik->mk", proj, proj), axis=1)
    bound[~available] = -np.inf
    order = np.argsort(-bound)
    best, best_value = -1, -np.inf
    for start in range(0, int(available.sum()), _E_CHUNK):
        chunk = order[start:start + _E_CHUNK]
        if bound[chunk[0]] <= best_value:
            break
        updated = minfo + np.einsum("mip,miq->mpq", blocks[chunk], blocks[chunk])
        values = np.linalg.eigvalsh(updated)[:, 0]
        i = int(np.argmax(values))
        if values[i] > best_value:
            best, best_value = int(chunk[i]), float(values[i])
    return best


def _best(minfo: Array, blocks: Array, criterion: Criterion,
          available: NDArray[np.bool_]) -> int:
    """The available candidate that improves the criterion most."""
    if criterion == "E":
        return _best_e(minfo, blocks, available)
    s = _scores(minfo, blocks, criterion)
    s[~available] = -np.inf
    return int(np.argmax(s))


def _scores(minfo: Array, blocks: Array, criterion: Criterion) -> Array:
    """The criterion after adding each candidate block (m, 3, p) to M (larger is better)."""
    inv = np.linalg.inv(minfo)
    jm = blocks @ inv                                    # (m, 3, p)
    small = np.eye(3) + jm @ np.swapaxes(blocks, 1, 2)   # (m, 3, 3): I + J M^-1 J^T
    if criterion == "D":
        return np.asarray(np.linalg.slogdet(small)[1])
    if criterion == "A":
        # trace (M + J^T J)^-1 = trace M^-1 - trace(M^-1 J^T S^-1 J M^-1)
        sol = np.linalg.solve(small, jm)                  # (m, 3, p)
        return np.asarray(np.einsum("mip,mip->m", jm, sol))  # the decrease of trace M^-1
    updated = minfo + np.einsum("mip,miq->mpq", blocks, blocks)
    return np.asarray(np.linalg.eigvalsh(updated)[:, 0])


def _value(minfo: Array, criterion: Criterion) -> float:
    if criterion == "D":
        return float(np.linalg.slogdet(minfo)[1])
    if criterion == "A":
        return float(np.trace(np.linalg.inv(minfo)))
    return float(np.linalg.eigvalsh(minfo)[0])


def _better(a: float, b: float, criterion: Criterion) -> bool:
    """Whether criterion value a beats b by a relative margin (A: smaller is better)."""
    tol = 1e-9 * max(abs(a), abs(b), 1e-300)
    return a < b - tol if criterion == "A" else a > b + tol


def _choose(blocks: Array, n: int, criterion: Criterion, *, exchange: bool = True,
            tally: Tally | None = None) -> list[int]:
    """n postures, greedily, then (``exchange``) up to 3 Fedorov exchange passes; ``tally``
    counts each scan of the candidates (n, then n per pass)."""
    m, _, p = blocks.shape
    mean = _information(blocks) / m
    ridge = _RIDGE * float(np.trace(mean)) / p * np.eye(p)
    chosen: list[int] = []
    minfo = ridge.copy()
    available = np.ones(m, dtype=bool)
    for _ in range(n):
        k = _best(minfo, blocks, criterion, available)
        chosen.append(k)
        available[k] = False
        minfo = minfo + blocks[k].T @ blocks[k]
        if tally is not None:
            tally.add()
    if not exchange:
        return chosen
    # Fedorov exchange: swap a chosen posture for the best candidate while it helps
    minfo = _information(blocks[chosen])
    best = _value(minfo + ridge, criterion)
    for _ in range(3):
        improved = False
        for slot in range(n):
            out = chosen[slot]
            without = minfo - blocks[out].T @ blocks[out]
            k = _best(without + ridge, blocks, criterion, available)
            trial = without + blocks[k].T @ blocks[k]
            value = _value(trial + ridge, criterion)
            if _better(value, best, criterion):
                available[out], available[k] = True, False
                chosen[slot], minfo, best = k, trial, value
                improved = True
            if tally is not None:
                tally.add()
        if not improved:
            break
    return chosen


def design_calibration(mech: Mechanism, n: int, *, criterion: Criterion = "D",
                       instrument_sigma: float = 0.01, candidates: int = 2000,
                       margin: float = 5.0, frame: str | None = None,
                       fix: tuple[str, ...] = (), free: tuple[str, ...] = (),
                       rng: np.random.Generator | None = None,
                       progress: Progress | None = None) -> CalibrationDesign:
    """Choose ``n`` postures that identify a mechanism's parameters best.

    Parameters
    ----------
    mech : Mechanism
        The device, its tolerances (the parameters' scales) and fixed flags.
    n : int
        Postures to measure (one replicate each: replicates add no new posture).
    criterion : {"D", "A", "E"}
    instrument_sigma : float
        The instrument's standard uncertainty per coordinate, mm (for the predictions).
    candidates : int
        About this many candidate postures on a grid over the admissible workspace.
    margin : float
        Kept free at every limit, in ``mech.margin_unit``.
    frame : str, optional
        The plan's frame (default: ``home`` when the mechanism has one, else ``device``).
    fix, free : tuple of str
        As for :func:`~kinverify.calibration.calibrate`.
    rng : numpy.random.Generator, optional
        Draws the run order (default: seed 0).
    progress : callable, optional
        Told ``(scans done, scans expected)``, a scan being one pass over the candidates for
        one posture: n for the plan that decides the holds (n more each time a hold changes
        the base set), n for the final plan and n per exchange pass (at most 3, fewer when one
        improves nothing); the last call has done == total (:mod:`kinverify.progress`).

    Raises
    ------
    InvalidInputError
        An unknown criterion, n too small to determine the base set, fewer candidates than n,
        a non-positive sigma.
    """
    mech = as_mechanism(mech)
    if criterion not in CRITERIA:
        raise InvalidInputError(f"criterion must be one of {', '.join(CRITERIA)}, got "
                                f"{criterion!r}", name="criterion")
    if not (isinstance(instrument_sigma, int | float) and math.isfinite(instrument_sigma)
            and instrument_sigma > 0):
        raise InvalidInputError(f"the instrument's standard uncertainty must be a positive "
                                f"length in mm, got {instrument_sigma!r}",
                                name="instrument_sigma")
    if isinstance(candidates, bool) or not isinstance(candidates, int) or candidates < 10:
        raise InvalidInputError(f"candidates must be a whole number >= 10, got {candidates!r}",
                                name="candidates")
    frame = frame or ("home" if "home" in mech.frames else "device")
    origin = mech.frame_origin(frame)
    q, placed = candidate_postures(mech, candidates, margin=margin)
    chosen_params, held = candidate_parameters(mech, fix, free)
    params = mech.parameters
    gauge = mech.calibration_gauge()
    uncertain = [i for i, p in enumerate(params) if p.name in held and p.name not in gauge
                 and p.uncertain]
    obs = Observations(q=q, measured=mech.embed(placed - origin),
                       point=tuple(map(str, range(len(q)))), origin=mech.embed(origin),
                       inputs_from="the candidate grid", source="<candidate grid>")
    probe = Problem(mech, obs, [*chosen_params, *uncertain])
    scales = np.concatenate([FRAME_SCALES, [default_scale(params[int(i)]) for i in probe.free]])
    x0 = np.concatenate([np.zeros(6), params.to_vector()[probe.free]])
    jac = probe.jacobian(x0)
    k_analysed = 6 + len(chosen_params)
    ident = analyse(jac[:, :k_analysed], probe.names[:k_analysed], scales[:k_analysed], len(q),
                    prefer=free, units=probe.units[:k_analysed], source="<candidate grid>")
    held |= {k: v.replace("at these postures", "at the candidate postures")
             + (" (although `free` named it)" if k in free else "")
             for k, v in ident.held.items()}
    base_cols = [probe.names.index(b) for b in ident.base if b not in held]
    p = len(base_cols)
    if not isinstance(n, int) or isinstance(n, bool) or 3 * n <= p:
        raise InvalidInputError(f"{n} posture(s) give {3 * n} equations for {p} unknowns "
                                f"({', '.join(probe.names[c] for c in base_cols)}): ask for at "
                                f"least {p // 3 + 1}", name="optimal")
    if n > len(q):
        raise InvalidInputError(f"{n} postures asked from {len(q)} candidates: ask for fewer, "
                                "or more `candidates`", name="optimal")
    unscaled = jac.reshape(len(q), 3, -1)
    tally = Tally(progress, 5 * n)
    while True:  # design, then hold what even a good plan cannot determine, and again
        blocks = (jac[:, base_cols] * scales[base_cols]).reshape(len(q), 3, len(base_cols))
        chosen = _choose(blocks, n, "D", exchange=False,   # the holds: on a D-optimal plan
                         tally=tally)
        jc = unscaled[chosen][:, :, base_cols]                      # (n, 3, p)
        cov = instrument_sigma**2 * np.linalg.pinv(np.einsum("kip,kiq->pq", jc, jc))
        names = [probe.names[c] for c in base_cols]
        sigma = {name: float(math.sqrt(max(cov[k, k], 0.0))) for k, name in enumerate(names)
                 if name not in FRAME_DOF}
        ratios = {name: s / default_scale(params[name]) for name, s in sigma.items()
                  if name not in free}
        worst = max(ratios, key=lambda k: ratios[k], default=None)
        if worst is None or ratios[worst] <= 1.0:
            break
        p_w = params[worst]
        held[worst] = (f"{n} well-chosen postures would determine it to +/- "
                       f"{_in_unit(sigma[worst], p_w.unit)}, no better than its own "
                       f"uncertainty +/- {_in_unit(default_scale(p_w), p_w.unit)}: held at "
                       "its nominal value")
        base_cols.remove(probe.names.index(worst))
        tally.expect((tally.total or 0) + n)
    chosen = _choose(blocks, n, criterion, tally=tally)  # the final base set, with exchanges
    consider_cols = [k for k, name in enumerate(probe.names)
                     if name in held and name not in gauge
                     and params[name].uncertain]
    variances = np.array([_variance(params[probe.names[k]]) for k in consider_cols])
    jc = unscaled[chosen][:, :, base_cols].reshape(-1, len(base_cols))
    inv = np.asarray(np.linalg.pinv(jc.T @ jc), dtype=np.float64)
    cov = instrument_sigma**2 * inv
    if consider_cols:  # what the held parameters' tolerances do to the estimates, as calibrate
        jh = unscaled[chosen][:, :, consider_cols].reshape(-1, len(consider_cols))
        gain = -inv @ (jc.T @ jh)
        cov = cov + (gain * variances) @ gain.T
    sigma = {name: float(math.sqrt(max(cov[k, k], 0.0))) for k, name in enumerate(names)
             if name not in FRAME_DOF}
    value = _value(_information(blocks[chosen]), criterion)
    poorly = tuple(name for name in sigma if sigma[name] > default_scale(params[name]))
    holdout = _predicted_holdout(jac.reshape(len(q), 3, -1)[chosen], base_cols, consider_cols,
                                 variances, instrument_sigma)
    gen = rng if rng is not None else np.random.default_rng(0)
    order = gen.permutation(n)
    picked = [chosen[i] for i in order]
    tally.finish()
    width = len(str(n))
    plan = Plan(run_order=np.arange(1, n + 1),
                point=tuple(f"P{k + 1:0{width}d}" for k in range(n)),
                role=("other",) * n,
                description=(f"{criterion}-optimal calibration posture",) * n,
                replicate=np.ones(n, dtype=np.int64), nominal=obs.measured[picked],
                inputs=q[picked], input_columns=mech.inputs, levels={}, frame=frame,
                kind=f"{criterion}-optimal calibration design, {n} postures from "
                     f"{len(q)} candidates")
    return CalibrationDesign(plan=plan, criterion=criterion, value=value,
                             candidates=len(q), base=tuple(names), held=held,
                             predicted_sigma=sigma, predicted_holdout_rms=holdout,
                             instrument_sigma=float(instrument_sigma), poorly_determined=poorly)


def _predicted_holdout(blocks: Array, base_cols: list[int], consider_cols: list[int],
                       variances: Array, sigma: float) -> float:
    """Expected held-out rms (leave one posture out) of a plan, mm: the noise at the point,
    the estimates' noise there, and what the held parameters' uncertainty leaves.

    ``blocks`` (n, 3, k) are the chosen postures' Jacobian rows (unscaled) of every unknown;
    ``consider_cols`` the held parameters' columns, of standard uncertainties^2 ``variances``.
    """
    jb = blocks[:, :, base_cols]                                     # (n, 3, p)
    jh = blocks[:, :, consider_cols]                                 # (n, 3, h)
    info = np.einsum("kip,kiq->pq", jb, jb)
    n, p, h = len(jb), len(base_cols), len(consider_cols)
    total = 0.0
    for i in range(n):
        inv = np.linalg.pinv(info - jb[i].T @ jb[i])
        total += sigma**2 * (3.0 + float(np.trace(jb[i] @ inv @ jb[i].T)))
        if h:
            rest = np.delete(np.arange(n), i)
            a = jb[rest].reshape(-1, p)
            gain = -inv @ (a.T @ jh[rest].reshape(-1, h))             # d(estimates)/d(held)
            effect = jh[i] + jb[i] @ gain                               # (3, h)
            total += float(np.sum(effect**2 * variances))
    return math.sqrt(total / n)


def _variance(p: Parameter) -> float:
    """A parameter's stated variance (0 when it states none)."""
    u = p.standard_uncertainty
    return 0.0 if u is None else u * u
