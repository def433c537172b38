"""The verification analysis of a measurement campaign: every statistic, and what they say.

:func:`analyze` runs, on nominal vs measured points of any mechanism:

1. the position error per observation (3-D distance and components) and its descriptive set;
2. the regression of the error on the nominal coordinates that vary (the paper's Table 4);
3. the 2^2 factorial analysis with centre points, when the campaign is one (Minitab's);
4. the Anderson-Darling test of the regression's residuals (the paper's Fig. 13);
5. ISO 9283 AP and RP per point, when points are replicated;
6. the best-fit registration that separates frame misalignment from mechanism error;
7. the upper normal tolerance bound of the error, beside the observed maximum;

and words conclusions from the numbers. A section that does not apply to the campaign (no
factorial design, no replicates, too few observations) is ``None`` with the reason in
:attr:`Analysis.notes`, never an exception.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from .._display import Table, Tabular, result_repr
from ..campaign.records import AXES, MeasurementSet
from ..errors import InvalidInputError, KinverifyError
from ..formatting import p_clause
from .registration import DOF, Registration, register
from .stats.descriptive import Descriptive, describe
from .stats.factorial import Factorial, analyze_factorial, design_from_data
from .stats.iso9283 import PoseStatistics, iso9283
from .stats.normality import Normality, anderson_darling
from .stats.regression import Regression, independent, regress
from .stats.tolerance import ToleranceBound, upper_tolerance_bound

__all__ = ["OBSERVATIONS_LISTED", "Analysis", "analyze"]


#: :meth:`Analysis.as_dict` lists each observation only for campaigns up to this size; a larger
#: one is given per point (``per_point``), and ``kinverify verify --observations-csv`` writes
#: every observation to a file beside the report.
OBSERVATIONS_LISTED = 10_000


@dataclasses.dataclass(frozen=True)
class Analysis(Tabular):
    """Everything :func:`analyze` computed; ``None`` sections are explained in ``notes``.

    In a notebook: a short ``repr``, an HTML table (``_repr_html_``) and ``to_frame()``, every
    observation's nominal and measured point, error vector and error (mm, in the campaign's
    frame).
    """

    measurements: MeasurementSet
    alpha: float
    error: NDArray[np.float64]
    error_stats: Descriptive
    predictors: tuple[str, ...]
    regression: Regression | None
    factorial: Factorial | None
    normality: Normality | None
    iso: dict[str, PoseStatistics] | None
    registration: Registration | None
    tolerance: ToleranceBound | None
    notes: dict[str, str]
    conclusions: tuple[str, ...]
    error_normality: Normality | None = None

    def term_label(self, key: str) -> str:
        """How a factorial term is named for people: ``A (x)``, ``AB (x x z)``, ``curvature``."""
        if self.factorial is None:
            return key
        fa, fb = self.factorial.design.factors
        return {"A": f"A ({fa})", "B": f"B ({fb})", "AB": f"AB ({fa} x {fb})"}.get(key, key)

    def significant_terms(self) -> list[str]:
        """The terms whose p-value is below alpha, labelled for people.

        The factorial's terms (A, B, AB, curvature) when the campaign is a factorial one, else
        the regression's coordinates; a p-value of exactly 0 (an overwhelming effect) counts.
        """
        if self.factorial is not None:
            p_of = {k: self.factorial.rows[k].p for k in ("A", "B", "AB", "curvature")
                    if k in self.factorial.rows}
            return [self.term_label(k) for k, p in p_of.items()
                    if p is not None and p < self.alpha]
        if self.regression is not None:
            return [k for k in self.regression.predictors
                    if self.regression.terms[k].p < self.alpha]
        return []

    @property
    def worst(self) -> tuple[str, int, float]:
        """(point, replicate, error in mm) of the largest error."""
        i = int(np.argmax(self.error))
        return self.measurements.point[i], int(self.measurements.replicate[i]), float(
            self.error[i])

    def __repr__(self) -> str:
        m, s = self.measurements, self.error_stats
        wp, wr, we = self.worst
        sd = "" if s.standard_deviation is None else f", sd {s.standard_deviation:.3f}"
        lines = [f"{s.count} observations of {len(m.points)} points, {m.frame} frame, mm",
                 f"error: mean {s.mean:.3f}{sd}, max {we:.3f} at point {wp} (replicate {wr})"]
        if self.regression is not None or self.factorial is not None:
            sig = self.significant_terms()
            lines.append(f"significant at alpha = {self.alpha:g}: "
                         f"{', '.join(sig) if sig else 'none'}")
        tb = self.tolerance
        if tb is not None:
            lines.append(f"tolerance bound: {tb.coverage:.0%} of errors below {tb.bound:.3f} "
                         f"({tb.confidence:.0%} confidence)")
        return result_repr("Analysis", lines)

    def _table(self) -> Table:
        m, s = self.measurements, self.error_stats
        wp, wr, we = self.worst
        summary = [("observations", f"{s.count} of {len(m.points)} points"),
                   ("mean error", f"{s.mean:.4f} mm"),
                   ("standard deviation", "-" if s.standard_deviation is None
                    else f"{s.standard_deviation:.4f} mm"),
                   ("largest error", f"{we:.4f} mm at point {wp} (replicate {wr})")]
        if self.regression is not None:
            summary.append(("regression R-sq", f"{self.regression.r_squared:.1%}"))
        if self.regression is not None or self.factorial is not None:
            sig = self.significant_terms()
            summary.append((f"significant at alpha = {self.alpha:g}",
                            ", ".join(sig) if sig else "none"))
        if self.registration is not None:
            summary.append(("frame misalignment's share", f"{self.registration.explained_share:.1%}"
                            " of the mean-square error"))
        if self.tolerance is not None:
            tb = self.tolerance
            summary.append((f"tolerance bound ({tb.coverage:.0%}, {tb.confidence:.0%} "
                            "confidence)", f"{tb.bound:.4f} mm"))
        cols: dict[str, object] = {"point": m.point, "role": m.role, "replicate": m.replicate,
                                   "order": m.order}
        for name, values in (("nominal", m.nominal), ("measured", m.measured),
                             ("delta", m.errors)):
            cols |= {f"{name}_{a}": values[:, k] for k, a in enumerate(AXES)}
        cols["error"] = self.error
        return Table(f"Verification analysis: every observation, mm, {m.frame} frame "
                     "(delta = measured - nominal, error = |delta|)", cols, summary,
                     notes=[f"{k}: {v}" for k, v in self.notes.items()])

    def _observation_rows(self) -> list[dict]:
        """Each observation as a row of the document (the arrays converted once)."""
        m = self.measurements
        rows = zip(m.point, m.role, m.replicate.tolist(), m.order.tolist(), m.nominal.tolist(),
                   m.measured.tolist(), m.errors.tolist(), self.error.tolist(), strict=True)
        return [{"point": p, "role": r, "replicate": k, "order": o, "nominal": nom,
                 "measured": meas, "delta": d, "error": e}
                for p, r, k, o, nom, meas, d, e in rows]

    def _per_point(self) -> list[dict]:
        """Each point's observations summarised: count, mean, sd and largest error, mean
        error vector (mm); every point's in one pass (no loop over points in numpy)."""
        m = self.measurements
        g = m.grouping
        if not g.names:
            return []
        n = g.counts
        first = g.order[g.bounds[:-1]]
        mean = g.means(self.error)
        sq = g.sums((self.error - mean[g.code]) ** 2)
        with np.errstate(invalid="ignore", divide="ignore"):
            sd = np.sqrt(sq / (n - 1))
        largest = np.maximum.reduceat(self.error[g.order], g.bounds[:-1])
        columns = zip(g.names, (m.role[k] for k in first.tolist()), n.tolist(),
                      m.nominal[first].tolist(), mean.tolist(), sd.tolist(),
                      (n > 1).tolist(), largest.tolist(), g.means(m.errors).tolist(),
                      strict=True)
        return [{"point": p, "role": r, "n": k, "nominal": nom, "mean_error": e,
                 "sd_error": s if several else None, "max_error": big, "mean_delta": d}
                for p, r, k, nom, e, s, several, big, d in columns]

    def _regression_dict(self) -> dict | None:
        """The regression's document, each unusual observation with its point and replicate."""
        if self.regression is None:
            return None
        doc = self.regression.as_dict()
        m = self.measurements
        for u in doc["unusual"]["observations"]:
            u["point"], u["replicate"] = m.point[u["index"]], int(m.replicate[u["index"]])
        return doc

    def as_dict(self) -> dict:
        """Every number, JSON-ready (the document of ``kinverify analyze --json``)."""
        m = self.measurements
        s = self.error_stats
        comp = m.errors
        doc: dict = {
            "source": m.source, "frame": m.frame, "n": len(m), "points": m.points,
            "alpha": self.alpha,
            "error": s.as_dict() | {
                "min": s.minimum, "max": s.maximum,
                "worst": {"point": self.worst[0], "replicate": self.worst[1],
                          "error": self.worst[2]}},
            "components": {a: describe(comp[:, k]).as_dict() for k, a in enumerate(AXES)},
            "observations_listed": len(m) <= OBSERVATIONS_LISTED,
            "observations": self._observation_rows() if len(m) <= OBSERVATIONS_LISTED else [],
            "per_point": self._per_point(),
            "predictors": list(self.predictors),
            "regression": self._regression_dict(),
            "factorial": self.factorial.as_dict() if self.factorial else None,
            "anderson_darling": self.normality.as_dict() if self.normality else None,
            "iso9283": {p: v.as_dict() for p, v in self.iso.items()} if self.iso else None,
            "registration": (self.registration.as_dict()
                             | {"deviations": self.registration.deviations(
                                 self.measurements.point)} if self.registration else None),
            "tolerance_bound": None if self.tolerance is None else self.tolerance.bound,
            "tolerance": None if self.tolerance is None else self.tolerance.as_dict() | {
                "normality_of_errors": (None if self.error_normality is None else
                                        {"a2": self.error_normality.a2,
                                         "p": self.error_normality.p,
                                         "normal": self.error_normality.p >= self.alpha})},
            "notes": self.notes,
            "conclusions": list(self.conclusions),
        }
        return doc


def _conclusions(a: Analysis) -> tuple[str, ...]:
    m, s = a.measurements, a.error_stats
    out = []
    wp, wr, we = a.worst
    out.append(
        f"The position error (3-D distance measured - nominal, n = {s.count}) has mean "
        f"{s.mean:.3f} mm and ranges from {s.minimum:.3f} to {s.maximum:.3f} mm (range "
        f"{s.range:.3f} mm); the largest, {we:.3f} mm, is at point {wp} (replicate {wr}). "
        f"The error's range is not its bound: every error is below {s.maximum:.3f} mm, not "
        f"below {s.range:.3f} mm.")
    if a.regression is not None:
        r = a.regression
        sig = [k for k in r.predictors if r.terms[k].p < a.alpha]
        terms = ", ".join(f"{k}: {r.terms[k].coef:+.4g} mm/mm ({p_clause(r.terms[k].p)})"
                          for k in r.predictors)
        lo = m.nominal.min(axis=0)
        hi = m.nominal.max(axis=0)
        corners = np.array(np.meshgrid(*[[lo[AXES.index(k)], hi[AXES.index(k)]]
                                         for k in r.predictors])).reshape(len(r.predictors), -1)
        pred = r.predict(**{k: corners[i] for i, k in enumerate(r.predictors)})
        j = int(np.argmax(pred))
        where = ", ".join(f"{k} = {corners[i, j]:.1f}" for i, k in enumerate(r.predictors))
        verdict = (f"the error depends on position: {', '.join(sig)} significant at alpha = "
                   f"{a.alpha:g}" if sig else f"no coordinate is significant at alpha = "
                   f"{a.alpha:g}")
        out.append(f"Regression of the error on the nominal {', '.join(r.predictors)} "
                   f"(R-sq {r.r_squared:.1%}, R-sq(pred) {r.r_squared_pred:.1%}, S = "
                   f"{r.s:.4f} mm): {terms}; {verdict}. The fitted error is largest, "
                   f"{pred[j]:.3f} mm, at the corner of the measured region where {where} mm.")
    if a.factorial is not None:
        f = a.factorial
        sig = [t for t in a.significant_terms() if t != "curvature"]
        p_of = {k: f.rows[k].p for k in ("A", "B", "AB") if k in f.rows}
        not_sig = [f"{a.term_label(k)} ({p_clause(p)})" for k, p in p_of.items()
                   if p is not None and p >= a.alpha]
        text = (f"Factorial analysis (2^2 with {int(f.design.center.sum())} centre "
                f"observations): significant at alpha = {a.alpha:g}: "
                f"{', '.join(sig) if sig else 'none'}")
        if not_sig:
            text += f"; not significant: {', '.join(not_sig)}"
        out.append(text + ".")
        if "curvature" in f.rows and f.center_mean is not None:
            c = f.rows["curvature"]
            corner_mean = float(np.mean(list(f.cell_means.values())))
            if c.p is not None and c.p < a.alpha:
                out.append(
                    f"Curvature is significant ({p_clause(c.p)}): the mean error at the centre, "
                    f"{f.center_mean:.3f} mm, differs from the corners' average, "
                    f"{corner_mean:.3f} mm, by {f.center_mean - corner_mean:+.3f} mm, so a "
                    "plane in the coordinates (the linear regression) does not describe the "
                    "error inside the region.")
            elif c.p is not None:
                out.append(f"Curvature is not significant ({p_clause(c.p)}): the centre's mean "
                           f"error, {f.center_mean:.3f} mm, is in line with the corners' "
                           f"{corner_mean:.3f} mm.")
    if a.normality is not None:
        nm = a.normality
        out.append(f"Anderson-Darling test of the regression residuals: A^2 = {nm.a2:.3f}, "
                   f"{p_clause(nm.p)}: " + (f"no evidence against normality at alpha = "
                                          f"{a.alpha:g}." if nm.p >= a.alpha else
                                          f"the residuals are not normal at alpha = "
                                          f"{a.alpha:g}."))
    if a.registration is not None:
        g = a.registration
        angle, axis = g.angle_axis
        t = g.translation
        out.append(
            f"A best-fit rigid {'similarity ' if 'scale' not in g.locked else ''}transform of "
            f"the measuring frame (rotation {angle:.3f} deg about [{axis[0]:.2f}, "
            f"{axis[1]:.2f}, {axis[2]:.2f}], translation [{t[0]:.3f}, {t[1]:.3f}, "
            f"{t[2]:.3f}] mm) removes {g.explained_share:.1%} of the mean-square error: the "
            f"rms error falls from {np.sqrt(np.mean(g.before**2)):.3f} to "
            f"{np.sqrt(np.mean(g.after**2)):.3f} mm (max {g.after.max():.3f} mm). That "
            "remainder is what the mechanism and the instrument owe; the rest a better "
            "work-object frame would remove. With "
            f"{len(m.points)} distinct points the fit can also absorb a mechanism error that "
            "varies linearly with position, so the share is an upper bound on the frame's.")
    if a.iso is not None:
        ap = max(a.iso.values(), key=lambda v: v.ap)
        rp = max(a.iso.values(), key=lambda v: v.rp)
        cycles = min(v.n for v in a.iso.values())
        out.append(f"ISO 9283: the worst accuracy AP is {ap.ap:.3f} mm at point {ap.point}, "
                   f"the worst repeatability RP {rp.rp:.3f} mm at point {rp.point}"
                   + (f" (from {cycles} cycles per point; ISO 9283 prescribes 30)."
                      if cycles < 30 else "."))
    tb = a.tolerance
    pooled = (" It pools all positions, and the error depends on position: it bounds the "
              "campaign's mix of points, not any one point." if a.regression is not None and any(
                  a.regression.terms[k].p < a.alpha for k in a.regression.predictors) else "")
    en = a.error_normality
    if en is None:
        normal = (" The bound assumes normal errors, "
                  + a.notes.get("normality_of_errors", "not tested") + ".")
    elif en.p >= a.alpha:
        normal = (f" The bound assumes normal errors: Anderson-Darling on the errors, A^2 = "
                  f"{en.a2:.3f}, {p_clause(en.p)}: no evidence against normality at alpha = "
                  f"{a.alpha:g}.")
    else:
        normal = (f" The bound assumes normal errors, and they are not (Anderson-Darling on "
                  f"the errors, A^2 = {en.a2:.3f}, {p_clause(en.p)}, at alpha = {a.alpha:g}): "
                  "read the bound as indicative only; the observed maximum is the "
                  "distribution-free bound.")
    if tb is None:
        out.append(f"No tolerance bound: {a.notes['tolerance'].removeprefix('not computed: ')}.")
        return tuple(out)
    out.append(f"With {tb.confidence:.0%} confidence, {tb.coverage:.0%} of errors lie below "
               f"{tb.bound:.3f} mm (normal tolerance bound, k = {tb.k:.3f}, n = {tb.n}); the "
               f"observed maximum {tb.maximum:.3f} mm covers {tb.coverage:.0%} with only "
               f"{tb.maximum_confidence:.0%} confidence.{pooled}{normal}")
    return tuple(out)


def _independent_axes(m: MeasurementSet, varying: tuple[str, ...]) -> tuple[str, ...]:
    """The varying nominal axes, without any that is a linear function of those before it."""
    keep: list[str] = []
    for axis in varying:
        if independent(m.nominal[:, [AXES.index(a) for a in (*keep, axis)]]):
            keep.append(axis)
    return tuple(keep)


def analyze(m: MeasurementSet, *, alpha: float = 0.01, coverage: float = 0.99,
            confidence: float = 0.95, lock: tuple[str, ...] = (),
            scale: bool = False) -> Analysis:
    """Run every analysis that applies to a campaign.

    Parameters
    ----------
    m : MeasurementSet
    alpha : float
        Significance level of the tests (the paper's 0.01).
    coverage, confidence : float
        Of the tolerance bound (99 % coverage with 95 % confidence by default).
    lock : tuple of str
        Registration degrees of freedom held at zero (rx, ry, rz, tx, ty, tz).
    scale : bool
        Let the registration fit a scale factor.
    """
    unknown = [d for d in lock if d not in DOF[:6]]
    if unknown:
        raise InvalidInputError(f"unknown degree of freedom {unknown[0]!r} (lockable: "
                                f"{', '.join(DOF[:6])})", name="lock")
    error = np.linalg.norm(m.errors, axis=1)
    notes: dict[str, str] = {}
    varying = tuple(a for k, a in enumerate(AXES) if np.ptp(m.nominal[:, k]) > 0)
    regression = normality = factorial = iso = registration = None
    independent = _independent_axes(m, varying)
    if independent != varying:
        dropped = [a for a in varying if a not in independent]
        notes["collinear"] = (f"{', '.join(dropped)} left out of the regression: over this "
                              f"campaign it is a linear function of {', '.join(independent)} "
                              "(the points lie on a line or a plane through the axes)")
    try:
        regression = regress(error, {a: m.nominal[:, AXES.index(a)] for a in independent},
                             confidence=1.0 - alpha)
    except KinverifyError as e:
        notes["regression"] = f"not computed: {e}"
    if regression is not None:
        try:
            normality = anderson_darling(regression.residuals)
        except KinverifyError as e:
            notes["anderson_darling"] = f"not computed: {e}"
    else:
        notes["anderson_darling"] = "not computed: no regression residuals"
    if len(varying) >= 2:
        try:
            factorial = analyze_factorial(error, design_from_data(m, (varying[0],
                                                                      varying[1])))
        except KinverifyError as e:
            notes["factorial"] = f"not a factorial campaign: {e}"
    else:
        notes["factorial"] = "not a factorial campaign: fewer than two nominal axes vary"
    try:
        iso = iso9283(m)
    except KinverifyError as e:
        notes["iso9283"] = f"not computed: {e}"
    try:
        registration = register(m.nominal, m.measured, scale=scale, lock=lock)
    except KinverifyError as e:
        notes["registration"] = f"not computed: {e}"
    error_normality = None
    if np.ptp(error) > 0:
        try:
            error_normality = anderson_darling(error)
        except KinverifyError as e:
            notes["normality_of_errors"] = f"not tested: {e}"
    else:
        notes["normality_of_errors"] = "not tested: every error is the same"
    bound = None
    if len(error) >= 2:
        bound = upper_tolerance_bound(error, coverage=coverage, confidence=confidence)
    else:
        notes["tolerance"] = ("not computed: a tolerance bound needs at least 2 observations "
                              "(an estimate of the spread)")
    partial = Analysis(m, alpha, error, describe(error), varying, regression, factorial,
                       normality, iso, registration, bound, notes, (), error_normality)
    return dataclasses.replace(partial, conclusions=_conclusions(partial))
