"""The main jobs as library calls, for a script or a notebook: ``kv.analyze``, ``kv.verify``
and ``kv.calibrate`` (``kv.uncertainty`` is :func:`kinverify.uncertainty.study.uncertainty`).

Each takes what its command takes, as a path or as an object already loaded: the campaign
(a measurement CSV, a :class:`~kinverify.campaign.records.MeasurementSet`, or None: the seed
paper's embedded Table 3), the device (a device file, a :class:`~kinverify.device.Device`, a
mechanism alone, or None: the built-in joint cutter) and, where it applies, the gauge study;
it returns the result object the command prints from, and prints nothing. The heavy
libraries (statsmodels, scipy.optimize, matplotlib) are imported when a job runs, never by
``import kinverify``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from os import PathLike
from typing import TYPE_CHECKING, Literal

from .loaders import DeviceLike, campaign_of, gauge_of, mechanism_of

if TYPE_CHECKING:
    import numpy as np

    from .calibration.fit import Calibration
    from .campaign.records import GaugeStudy, MeasurementSet
    from .report.build import Report
    from .verification.analysis import Analysis

__all__ = ["analyze", "calibrate", "verify"]

Data = str | PathLike[str] | None
"""A campaign: a measurement CSV's path, or None (the embedded example)."""


def _default_gauge(data: object, gauge: str | PathLike[str] | GaugeStudy | None
                   ) -> str | PathLike[str] | GaugeStudy | None:
    """The gauge study to use: the one given, else the embedded one with the embedded data
    (as the commands do), else none."""
    if gauge is None and data is None:
        from .examples import GAUGE_FILE, example_path

        return example_path(GAUGE_FILE)
    return gauge


def analyze(data: Data | MeasurementSet = None, device: DeviceLike = None, *,
            alpha: float = 0.01, coverage: float = 0.99, confidence: float = 0.95,
            lock: Sequence[str] = (), scale: bool = False) -> Analysis:
    """The verification statistics of a campaign (``kinverify analyze``).

    A campaign that records the device's commanded inputs (``e1, e2``; ``q1, q2``) is compared
    with the device's prediction from them; without them, with the file's nominal columns
    (:func:`kinverify.campaign.prediction.predicted_campaign`).

    Parameters
    ----------
    data : path or MeasurementSet, optional
        The campaign (mm, in its frame); None: the embedded example (the paper's Table 3).
    device : path, Device or Mechanism, optional
        A device file, a device (:func:`kinverify.load_device`) or a mechanism alone; None:
        the built-in joint cutter.
    alpha : float
        Significance level of the tests.
    coverage, confidence : float
        Of the tolerance bound.
    lock : sequence of str
        Registration degrees of freedom held at zero (``rx, ry, rz, tx, ty, tz``).
    scale : bool
        Let the registration fit a scale factor.

    Returns
    -------
    Analysis
        Every statistic (:class:`kinverify.verification.analysis.Analysis`); in a notebook a
        short ``repr``, an HTML table and ``to_frame()`` of every observation.

    Raises
    ------
    DatasetError, DeviceFileError, InvalidInputError
        A file that cannot be read, a bad option (naming it).
    """
    from .campaign.prediction import predicted_campaign
    from .verification.analysis import analyze as run

    mech = mechanism_of(device)
    m = campaign_of(data, mech)
    return run(predicted_campaign(m, mech).campaign, alpha=alpha, coverage=coverage,
               confidence=confidence, lock=tuple(lock), scale=scale)


def verify(data: Data | MeasurementSet = None, device: DeviceLike = None, *,
           gauge: str | PathLike[str] | GaugeStudy | None = None,
           out: str | PathLike[str] = "kinverify-report", tolerance: float | None = None,
           instrument_sigma: float | None = None, calibrate: bool = False,
           fix: Sequence[str] = (), free: Sequence[str] = (), alpha: float = 0.01,
           coverage: float = 0.99, confidence: float = 0.95, lock: Sequence[str] = (),
           scale: bool = False, pdf: bool = False, paper: Literal["A4", "letter"] = "A4",
           observations_csv: bool = False, date: str | None = None) -> Report:
    """The main job (``kinverify verify``): verify the kinematics against a campaign and
    write the report folder.

    ``verify`` wraps :func:`kinverify.verifying.verify_campaign` (``kv.verify_campaign``) and
    returns its report: the same job, for a campaign in a file or in memory.
    ``verify_campaign`` also verifies a campaign from a store, takes the limits as an
    ``Acceptance``, tells its steps to a ``progress`` callback and returns the report with
    what it rests on (the inputs' files and SHA-256, the device, the store's campaign).

    Parameters
    ----------
    data : path or MeasurementSet, optional
        The campaign; None: the embedded example (the paper's Table 3, with its gauge study,
        Table 1, unless ``gauge`` says otherwise).
    device : path, Device or Mechanism, optional
        A device file, a device (:func:`kinverify.load_device`: its [acceptance] table is the
        default tolerance, its calibration record and [uncertainty] table enter the budget)
        or a mechanism alone; None: the built-in joint cutter.
    gauge : path or GaugeStudy, optional
        The instrument's gauge study.
    out : path
        The report's folder (``report.html``, ``results.json``, ``figures/``), replaced whole
        at the end of the run; a folder of other files is refused.
    tolerance : float, optional
        The largest position error the device may have, mm: the report opens with the verdict
        (default: the device file's ``[acceptance]`` table, if any).
    instrument_sigma : float, optional
        The instrument's standard uncertainty per coordinate, mm (default: the gauge study's,
        else the replicates' scatter, else unknown: no verdict).
    calibrate : bool
        Also calibrate the device on the campaign (the report gains its section); ``fix``
        and ``free`` name parameters to hold or to estimate regardless.
    alpha, coverage, confidence, lock, scale
        As :func:`analyze`'s.
    pdf : bool
        Also print the report to ``report.pdf`` (headless Chromium).
    paper : {"A4", "letter"}
        The printed page's size.
    observations_csv : bool
        Also write ``observations.csv``, every observation with its error.
    date : str, optional
        The report's date, ``YYYY-MM-DD`` (default: SOURCE_DATE_EPOCH's day, else none).

    Returns
    -------
    Report
        What was written and computed (:class:`kinverify.report.build.Report`: its
        ``verdict``, ``analysis``, ``document`` and paths); in a notebook a short ``repr``, an
        HTML table and ``to_frame()`` of each observation's error, U and decision.

    Raises
    ------
    DatasetError, DeviceFileError, InvalidInputError
        A file that cannot be read, a bad option (naming it).
    ReportBusyError, WriteError
        ``out`` taken by another run, or not writable (said before any work).
    """
    from .verifying import verify_campaign

    return verify_campaign(data, device=device, gauge=gauge, out=out, tolerance=tolerance,
                           instrument_sigma=instrument_sigma, calibrate=calibrate, fix=fix,
                           free=free, alpha=alpha, coverage=coverage, confidence=confidence,
                           lock=lock, scale=scale, pdf=pdf, paper=paper,
                           observations_csv=observations_csv, date=date).report


def calibrate(data: Data | MeasurementSet = None, device: DeviceLike = None, *,
              gauge: str | PathLike[str] | GaugeStudy | None = None,
              instrument_sigma: float | None = None,
              loss: Literal["soft_l1", "huber", "linear"] = "soft_l1",
              fix: Sequence[str] = (), free: Sequence[str] = (), folds: int = 5,
              rng: np.random.Generator | None = None,
              prior: Mapping[str, float] | None = None) -> Calibration:
    """Calibrate a device's kinematic parameters and the measuring frame from a campaign
    (``kinverify calibrate``).

    Says what the campaign can and cannot identify (and holds the rest at nominal, with the
    reason), fits the rest with a robust loss and validates on held-out points
    (:func:`kinverify.calibration.fit.calibrate`). The corrected device file is
    ``kinverify.calibration.export.Export(cal, campaign=..., device=dev)``'s to write (with
    ``dev = kv.load_device(...)``, the device's ``[acceptance]`` and ``[uncertainty]`` kept).

    Parameters
    ----------
    data : path or MeasurementSet, optional
        The campaign (mm, in any frame of the instrument's: the calibration fits it); None:
        the embedded example (the paper's 5 points, with its gauge study unless ``gauge``
        says otherwise: little can be identified, and the result says so).
    device : path, Device or Mechanism, optional
        A device file, a device (:func:`kinverify.load_device`) or a mechanism alone; None:
        the built-in joint cutter.
    gauge : path or GaugeStudy, optional
        The instrument's gauge study: its standard uncertainty.
    instrument_sigma : float, optional
        The instrument's standard uncertainty per coordinate, mm (overrides the gauge;
        without either it is estimated from the campaign).
    loss : {"soft_l1", "huber", "linear"}
    fix, free : sequence of str
        Parameters to hold at nominal, or to estimate regardless.
    folds : int
        k of the k-fold validation (0: leave-one-point-out only).
    rng : numpy.random.Generator, optional
        Shuffles the points into the folds (default: seed 0).
    prior : dict, optional
        ``{name: width}``: a Gaussian prior on these parameters at the device's values, of
        these standard deviations in their units (a regularised calibration: the maximum a
        posteriori estimate; ``kinverify calibrate --model regularised`` chooses the widths).

    Returns
    -------
    Calibration
        Every parameter's estimate and uncertainty, the frame, the evidence and the verdict
        (:class:`kinverify.calibration.fit.Calibration`); in a notebook a short ``repr``, an
        HTML table and ``to_frame()`` of the parameters.

    Raises
    ------
    DatasetError, DeviceFileError, InvalidInputError
        A file that cannot be read, a bad option (naming it).
    """
    from .calibration.fit import calibrate as run

    mech = mechanism_of(device)
    m = campaign_of(data, mech)
    return run(mech, m, gauge=gauge_of(_default_gauge(data, gauge)),
               instrument_sigma=instrument_sigma, loss=loss, fix=tuple(fix), free=tuple(free),
               folds=folds, rng=rng, prior=prior)
