"""What a campaign can tell about a mechanism's parameters, before any fit.

The Jacobian of the measurements with respect to the unknowns, each column multiplied by the
unknown's scale (its standard uncertainty, or the frame's 1 mrad and 1 mm), says how far the
measurements move when an unknown moves by one unit of its own uncertainty. Its singular values
and condition number measure how well the campaign's postures determine them; a QR
decomposition with column pivoting picks a **base set**: the frame's six DOFs (always
estimated: a calibration that cannot place the measuring frame cannot be trusted) and, among the
mechanism's parameters, those whose effect the others and the frame cannot reproduce. The rest
is held at its nominal value, each with the reason in words: it does not move the measured
point at all, or its effect equals a combination of the estimated ones (named, with the
coefficients) at these postures.

The observability indices of Sun and Hollerbach (2008), from the L singular values
sigma_1 >= ... >= sigma_L of the base set's scaled Jacobian and the number m of measured
postures: O1 = (sigma_1 ... sigma_L)^(1/L) / sqrt(m) (D-optimality), O2 = sigma_L / sigma_1
(the inverse condition number), O3 = sigma_L (E-optimality), O4 = sigma_L^2 / sigma_1 (the noise
amplification index), O5 = 1 / (1/sigma_1 + ... + 1/sigma_L) (A-optimality).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from ..errors import DatasetError
from ..mechanism import display_unit

__all__ = ["CORRELATION_LIMIT", "RANK_TOLERANCE", "Identifiability", "analyse",
           "observability_indices"]

Array = NDArray[np.float64]

#: A pivot of the QR decomposition below this share of the largest column's norm counts as
#: zero: the parameter's effect is a combination of the others' (to this precision).
RANK_TOLERANCE = 1e-8
#: Correlations of the base set's estimates listed beyond this magnitude.
CORRELATION_LIMIT = 0.9
#: A held parameter's combination is written with at most this many terms: the fewest whose
#: own combination is as exact as all the estimated unknowns' together, else this many and
#: what they leave of its effect.
COMBINATION_TERMS = 4


@dataclasses.dataclass(frozen=True)
class Identifiability:
    """What a campaign can identify.

    Attributes
    ----------
    names : tuple of str
        The unknowns analysed: the frame's six DOFs, then the mechanism's candidate parameters.
    singular_values : ndarray
        Of the scaled Jacobian of every unknown analysed, descending.
    rank : int
        Its numerical rank.
    condition_number : float
        sigma_max / sigma_min of the base set's scaled Jacobian.
    base : tuple of str
        The unknowns estimated (frame first).
    held : dict
        Mechanism parameters held at nominal, with the reason, in words.
    correlated : list of (str, str, float)
        Pairs of the base set whose estimates correlate beyond 0.9 (from the scaled Jacobian).
    observability : dict
        O1 ... O5 of the base set (Sun and Hollerbach).
    """

    names: tuple[str, ...]
    singular_values: Array
    rank: int
    condition_number: float
    base: tuple[str, ...]
    held: dict[str, str]
    correlated: list[tuple[str, str, float]]
    observability: dict[str, float]

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (the ``identifiability`` of ``calibrate --json``)."""
        return {"unknowns": list(self.names), "rank": self.rank,
                "singular_values": self.singular_values.tolist(),
                "condition_number": self.condition_number, "base": list(self.base),
                "fixed": dict(self.held),
                "correlated": [{"a": a, "b": b, "correlation": r}
                               for a, b, r in self.correlated],
                "observability": dict(self.observability)}


def observability_indices(sigma: Array, m: int) -> dict[str, float]:
    """O1 ... O5 of Sun and Hollerbach from singular values ``sigma`` (descending) of m
    postures' scaled Jacobian."""
    s = np.asarray(sigma, dtype=np.float64)
    if s.size == 0 or s[-1] <= 0:
        return {k: 0.0 for k in ("O1", "O2", "O3", "O4", "O5")}
    return {"O1": float(np.exp(np.mean(np.log(s))) / np.sqrt(m)), "O2": float(s[-1] / s[0]),
            "O3": float(s[-1]), "O4": float(s[-1] ** 2 / s[0]),
            "O5": float(1.0 / np.sum(1.0 / s))}


def _combination(name: str, column: Array, basis: Array, names: Sequence[str],
                 scales: Array, scale: float, factors: Array | None = None,
                 factor: float = 1.0) -> str:
    """The reason a parameter is held: no effect, or the combination of the base set its
    effect equals (coefficients in the parameters' units at the user's edge: ``factors``
    converts each basis unknown's unit, ``factor`` the parameter's)."""
    norm = float(np.linalg.norm(column))
    if norm == 0.0 or norm <= RANK_TOLERANCE * float(np.linalg.norm(basis, axis=0).max(
            initial=0.0)):
        return "does not move the measured point at these postures: held at its nominal value"
    coef, *_ = np.linalg.lstsq(basis, column, rcond=None)
    rest = float(np.linalg.norm(column - basis @ coef)) / norm
    weight = np.abs(coef) * np.linalg.norm(basis, axis=0)
    order = [int(k) for k in np.argsort(-weight) if weight[k] > 0.0]
    # the fewest terms (at most COMBINATION_TERMS) whose own least-squares combination is as
    # exact as the whole one's; else the largest ones, and what they leave said
    shown, left = order, rest
    for m in range(1, min(len(order), COMBINATION_TERMS) + 1):
        sub = order[:m]
        c_sub, *_ = np.linalg.lstsq(basis[:, sub], column, rcond=None)
        left_m = float(np.linalg.norm(column - basis[:, sub] @ c_sub)) / norm
        if left_m <= max(rest, 0.0) + 1e-9 or m == min(len(order), COMBINATION_TERMS):
            shown, left = sub, left_m
            coef_shown = c_sub
            break
    else:   # pragma: no cover - order is never empty for a non-zero column
        coef_shown = coef[shown]
    # effect of d(name) = sum_k coef_k * scale_k / scale * d(k), in unscaled units
    unscaled = coef_shown * scales[shown] / scale
    if factors is not None:
        unscaled = unscaled * factors[shown] / factor
    terms = ", ".join(f"{u:+.4g} x its change in {names[k]}"
                      for u, k in zip(unscaled, shown, strict=True))
    frame = " (the measuring frame's DOFs included)" if any(
        names[k] in ("rx", "ry", "rz", "tx", "ty", "tz") for k in shown) else ""
    if left < 1e-9:
        within = "exactly"
    elif len(shown) < len(order) and left > rest + 1e-9:
        within = (f"to within {100 * left:.2g}% of its effect (all {len(order)} estimated "
                  f"unknowns together: {_within(rest)})")
    else:
        within = _within(rest)
    return (f"at these postures it moves the measured points as {terms} would{frame}, "
            f"{within}: the campaign cannot tell them apart; held at its nominal value")


def _within(rest: float) -> str:
    return "exactly" if rest < 1e-9 else f"to within {100 * rest:.2g}% of its effect"


def analyse(jacobian: Array, names: Sequence[str], scales: Sequence[float] | Array,
            postures: int, *, prefer: Sequence[str] = (), units: Sequence[str] | None = None,
            source: str = "<campaign>") -> Identifiability:
    """The identifiability of the unknowns ``names`` (the frame's six first) from the
    measurements' Jacobian (3 m, p) at the campaign's postures.

    ``prefer`` names parameters to keep in the base set where a choice exists (those a user
    freed): they are pivoted first, the others against what they and the frame explain.
    ``units`` (one per unknown, e.g. ``rad``) words the combinations in the units at the
    user's edge (degrees for radians); without them, in the unknowns' own.

    Raises
    ------
    DatasetError
        The frame itself is not determined (the points are coincident or collinear).
    """
    s = np.asarray(scales, dtype=np.float64)
    js = np.asarray(jacobian, dtype=np.float64) * s
    names = tuple(names)
    sv = np.asarray(np.linalg.svd(js, compute_uv=False) if js.size else np.zeros(0),
                    dtype=np.float64)
    frame, mech = js[:, :6], js[:, 6:]
    qf, rf, piv_f = scipy.linalg.qr(frame, mode="economic", pivoting=True)
    top = np.abs(rf[0, 0]) if rf.size else 0.0
    frame_rank = int(np.sum(np.abs(np.diag(rf)) > RANK_TOLERANCE * max(top, 1e-300)))
    if frame_rank < 6:
        missing = [names[piv_f[k]] for k in range(frame_rank, 6)]
        raise DatasetError(f"the campaign does not determine the measuring frame "
                           f"({', '.join(missing)} cannot be told apart: its points are "
                           "coincident or collinear); a calibration needs postures spread over "
                           "the plane", path=source)
    held: dict[str, str] = {}
    base_mech: list[int] = []
    if mech.shape[1]:
        scale = max(float(np.linalg.norm(js, axis=0).max()), 1e-300)
        first = [k for k in range(mech.shape[1]) if names[6 + k] in prefer]
        rest = [k for k in range(mech.shape[1]) if names[6 + k] not in prefer]
        known = qf
        dropped: list[int] = []
        for group in (first, rest):
            if not group:
                continue
            projected = mech[:, group] - known @ (known.T @ mech[:, group])
            q_g, rm, piv = scipy.linalg.qr(projected, mode="economic", pivoting=True)
            diag = np.abs(np.diag(rm)) if rm.size else np.zeros(0)
            rank_g = int(np.sum(diag > RANK_TOLERANCE * scale))
            base_mech += [group[int(p)] for p in piv[:rank_g]]
            dropped += [group[int(p)] for p in piv[rank_g:]]
            known = np.hstack([known, q_g[:, :rank_g]])
        base_mech.sort()
        basis_cols = list(range(6)) + [6 + k for k in base_mech]
        basis = js[:, basis_cols]
        basis_names = [names[c] for c in basis_cols]
        factors = (np.array([display_unit(u)[1] for u in units]) if units is not None
                   else np.ones(len(names)))
        for p in dropped:
            col = 6 + p
            held[names[col]] = _combination(names[col], js[:, col], basis, basis_names,
                                            s[basis_cols], float(s[col]),
                                            factors[basis_cols], float(factors[col]))
    base_cols = list(range(6)) + [6 + k for k in base_mech]
    jb = js[:, base_cols]
    sb = np.asarray(np.linalg.svd(jb, compute_uv=False), dtype=np.float64)
    correlated: list[tuple[str, str, float]] = []
    try:
        cov = np.linalg.inv(jb.T @ jb)
        d = np.sqrt(np.diag(cov))
        corr = cov / np.outer(d, d)
        for i in range(len(base_cols)):
            for j in range(i + 1, len(base_cols)):
                if abs(corr[i, j]) > CORRELATION_LIMIT:
                    correlated.append((names[base_cols[i]], names[base_cols[j]],
                                       float(corr[i, j])))
    except np.linalg.LinAlgError:
        pass
    rank = int(np.sum(sv > RANK_TOLERANCE * (sv[0] if sv.size else 1.0)))
    return Identifiability(
        names=names, singular_values=sv, rank=rank,
        condition_number=float(sb[0] / sb[-1]) if sb[-1] > 0 else float("inf"),
        base=tuple(names[c] for c in base_cols), held=held, correlated=correlated,
        observability=observability_indices(sb, postures))
