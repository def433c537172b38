"""The ``kinverify`` command line: parses, calls the library, formats. Nothing else.

Every command prints human-readable tables (Rich) or, with ``--json``, one JSON
document on stdout. Bad input of any kind ends in one line on stderr,
``kinverify: error: ...``, and exit code 2, never a traceback.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import click
import numpy as np
from rich.console import Console
from rich.table import Table

from . import __version__
from .errors import KinverifyError
from .examples import COORDINATES_FILE, GAUGE_FILE, JOINT_CUT_FILE, example_path
from .geometry import DeviceGeometry, load_geometry
from .kinematics import Posture, forward, inverse

# Tables keep their shape when piped: 120 columns unless a terminal says otherwise.
_out = Console(highlight=False, width=None if sys.stdout.isatty() else 120)

# ------------------------------------------------------------------ shared options
_device_option = click.option(
    "--device", "device_file", type=click.Path(dir_okay=False, path_type=Path), default=None,
    help="Device file (TOML). Default: the illustrative geometry that ships inside.")
_json_option = click.option("--json", "as_json", is_flag=True,
                            help="Print one JSON document instead of tables.")


def _emit_json(doc: dict[str, Any]) -> None:
    click.echo(json.dumps(doc, indent=2, allow_nan=False))


def _num(v: Any) -> float | None:
    """A float for JSON (None for NaN)."""
    f = float(v)
    return None if math.isnan(f) else f


def _posture_doc(p: Posture) -> dict[str, Any]:
    """The JSON fields of one posture (scalars)."""
    return {
        "theta1_deg": _num(p.theta1_deg), "theta2_deg": _num(p.theta2_deg),
        "theta1_rad": _num(p.theta1), "theta2_rad": _num(p.theta2),
        "r1_mm": _num(p.r1), "r2_mm": _num(p.r2),
        "e1_counts": _num(p.e1), "e2_counts": _num(p.e2),
        "e1_whole": int(p.e1_whole), "e2_whole": int(p.e2_whole),
        "c_device": [_num(v) for v in p.c_device], "c_home": [_num(v) for v in p.c_home],
        "e_device": [_num(v) for v in p.e_device], "e_home": [_num(v) for v in p.e_home],
    }


def _posture_table(p: Posture, title: str) -> Table:
    t = Table(title=title, title_justify="left")
    t.add_column("quantity")
    t.add_column("value", justify="right")
    t.add_column("unit")
    rows = [
        ("theta1 (yoke, ZOP)", f"{float(p.theta1_deg):.6f}", "deg"),
        ("theta2 (handle, XPC)", f"{float(p.theta2_deg):.6f}", "deg"),
        ("r1 (left-right actuator)", f"{float(p.r1):.6f}", "mm"),
        ("r2 (up-down actuator)", f"{float(p.r2):.6f}", "mm"),
        ("E1", f"{float(p.e1):.3f}  (whole: {int(p.e1_whole)})", "counts"),
        ("E2", f"{float(p.e2):.3f}  (whole: {int(p.e2_whole)})", "counts"),
        ("C, device frame", "({:.6f}, {:.6f})".format(*p.c_device), "mm"),
        ("C, home frame", "({:.6f}, {:.6f})".format(*p.c_home), "mm"),
        ("E (blade edge), device frame", "({:.6f}, {:.6f})".format(*p.e_device), "mm"),
        ("E (blade edge), home frame", "({:.6f}, {:.6f})".format(*p.e_home), "mm"),
    ]
    for row in rows:
        t.add_row(*row)
    return t


def _device_note(g: DeviceGeometry, device_file: Path | None) -> str:
    return f"device: {g.name}" + (f" ({device_file})" if device_file else " (built-in)")


# ------------------------------------------------------------------ the commands
@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="kinverify")
def cli() -> None:
    """Kinematics and kinematics verification of the joint-cutting device.

    Millimetres and degrees at this interface; frames: device (O-XZ) and home
    (origin at C in the home posture). See docs/conventions.md.
    """


@cli.command()
@_device_option
@_json_option
def device(device_file: Path | None, as_json: bool) -> None:
    """Show the device geometry, its derived values and its workspace's extent."""
    from .errors import UnreachableError
    from .workspace import workspace

    g = load_geometry(device_file)
    try:
        ws = workspace(g, edge_points=200, grid=41)
        doc = g.as_dict() | {"workspace_area_mm2": ws.area,
                             "workspace_bbox_device": [list(ws.bbox[0]), list(ws.bbox[1])]}
    except UnreachableError as e:  # the geometry is still worth showing
        ws = None
        doc = g.as_dict() | {"workspace_area_mm2": None, "workspace_bbox_device": None,
                             "workspace_error": str(e)}
    if as_json:
        _emit_json(doc)
        return
    t = Table(title=_device_note(g, device_file), title_justify="left")
    t.add_column("parameter")
    t.add_column("value", justify="right")
    t.add_column("meaning")
    meaning = {
        "R": "yoke |OP|, mm", "L": "handle |PC|, mm", "L2": "|PP2| = |OO2|, mm",
        "R1": "|OP1|, mm", "r1_home": "left-right actuator at home, mm", "Rc": "blade radius, mm",
        "kappa1": "mm per count, actuator 1", "kappa2": "mm per count, actuator 2",
        "r1_min": "stroke r1, mm", "r1_max": "", "r2_min": "stroke r2, mm", "r2_max": "",
        "L1": "|OO1| (derived), mm", "theta0_deg": "atan2(R1, r1_home) (derived), deg",
        "Lc": "|PE| = sqrt(L^2 + Rc^2) (derived), mm",
        "theta3_deg": "atan2(Rc, L) (derived), deg", "r2_home": "up-down actuator at home, mm",
    }
    for key, text in meaning.items():
        t.add_row(key, f"{doc[key]:.6g}", text)
    t.add_row("C at home", "({:g}, {:g})".format(*g.centre_home), "device frame, mm")
    if ws is not None:
        t.add_row("workspace area", f"{ws.area:.1f}", "mm^2")
        (x0, z0), (x1, z1) = ws.bbox
        t.add_row("workspace x", f"[{x0:.2f}, {x1:.2f}]", "device frame, mm")
        t.add_row("workspace z", f"[{z0:.2f}, {z1:.2f}]", "device frame, mm")
    _out.print(t)
    if ws is None:
        _out.print(f"workspace: {doc['workspace_error']}")


@cli.command()
@click.option("--e1", type=float, help="Encoder count 1 (from the homing position).")
@click.option("--e2", type=float, help="Encoder count 2 (from the homing position).")
@click.option("--r1", type=float, help="Left-right actuator length, mm.")
@click.option("--r2", type=float, help="Up-down actuator length, mm.")
@click.option("--theta1", type=float, help="Yoke angle ZOP, degrees.")
@click.option("--theta2", type=float, help="Handle angle XPC, degrees.")
@_device_option
@_json_option
def fk(e1: float | None, e2: float | None, r1: float | None, r2: float | None,
       theta1: float | None, theta2: float | None, device_file: Path | None,
       as_json: bool) -> None:
    """Forward kinematics from counts (--e1 --e2), lengths (--r1 --r2) or angles."""
    pairs = {"counts": (e1, e2), "lengths": (r1, r2), "angles": (theta1, theta2)}
    flags = {"counts": "--e1 --e2", "lengths": "--r1 --r2", "angles": "--theta1 --theta2"}
    given = [k for k, (a, b) in pairs.items() if a is not None or b is not None]
    if len(given) != 1 or None in pairs[given[0]]:
        raise click.UsageError("give exactly one pair: --e1 N --e2 N, --r1 MM --r2 MM, "
                               "or --theta1 DEG --theta2 DEG")
    kind = given[0]
    a, b = pairs[kind]
    g = load_geometry(device_file)
    if kind == "angles":
        p = forward(g, angles=(math.radians(a), math.radians(b)))
    else:
        p = forward(g, **{kind: (a, b)})
    if as_json:
        _emit_json({"input": {kind: [a, b]}, "device": g.name} | _posture_doc(p))
        return
    _out.print(_posture_table(p, f"fk from {kind} {flags[kind]} = ({a:g}, {b:g}); "
                                 f"{_device_note(g, device_file)}"))


@cli.command()
@click.option("--x", "x", type=float, required=True, help="Target x, mm.")
@click.option("--z", "z", type=float, required=True, help="Target z, mm.")
@click.option("--point", type=click.Choice(["C", "E"]), default="C", show_default=True,
              help="Blade centre C or blade edge E.")
@click.option("--frame", type=click.Choice(["device", "home"]), default="device",
              show_default=True, help="Frame of the target.")
@_device_option
@_json_option
def ik(x: float, z: float, point: str, frame: str, device_file: Path | None,
       as_json: bool) -> None:
    """Inverse kinematics: angles, lengths and encoder counts for a target point."""
    g = load_geometry(device_file)
    p = inverse(g, x, z, point=point, frame=frame)  # type: ignore[arg-type]
    if as_json:
        _emit_json({"target": {"x": x, "z": z, "point": point, "frame": frame},
                    "device": g.name} | _posture_doc(p))
        return
    _out.print(_posture_table(p, f"ik for {point} = ({x:g}, {z:g}) mm, {frame} frame; "
                                 f"{_device_note(g, device_file)}"))


@cli.command(name="workspace")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="Figure to write (.png or .svg).")
@_device_option
@_json_option
def workspace_cmd(out: Path, device_file: Path | None, as_json: bool) -> None:
    """Compute the workspace of C and draw it with the Jacobian's conditioning."""
    from .figures import save_figure, workspace_figure
    from .workspace import workspace

    if out.suffix.lower() not in (".png", ".svg"):
        raise click.BadParameter(f"'{out}' must end in .png or .svg", param_hint="--out")
    g = load_geometry(device_file)
    ws = workspace(g)
    save_figure(workspace_figure(ws, g), out)
    doc = {
        "device": g.name, "figure": str(out), "area_mm2": ws.area,
        "bbox_device": [list(ws.bbox[0]), list(ws.bbox[1])],
        "condition_lengths": {"min": float(np.nanmin(ws.condition)),
                              "max": float(np.nanmax(ws.condition))},
        "condition_angles": {"min": float(np.nanmin(ws.task_condition)),
                             "max": float(np.nanmax(ws.task_condition))},
        "fold_free": ws.fold_free, "boundary_points": len(ws.boundary),
    }
    if as_json:
        _emit_json(doc)
        return
    (x0, z0), (x1, z1) = ws.bbox
    _out.print(f"workspace of C ({_device_note(g, device_file)})")
    _out.print(f"  area {ws.area:.1f} mm^2; x in [{x0:.2f}, {x1:.2f}] mm, z in [{z0:.2f}, "
               f"{z1:.2f}] mm (device frame)")
    _out.print(f"  condition number of d(x,z)/d(r1,r2): {doc['condition_lengths']['min']:.3f} "
               f"to {doc['condition_lengths']['max']:.3f}"
               + ("" if ws.fold_free else "  (a singularity lies inside the strokes)"))
    _out.print(f"  figure: {out}")


@cli.command()
@click.argument("data", required=False, default=None,
                type=click.Path(dir_okay=False, path_type=Path))
@click.option("--gauge", "gauge_file", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="Gauge-study CSV (default: the embedded one when DATA is not "
                                 "given, none otherwise).")
@_device_option
@click.option("--out", type=click.Path(file_okay=False, path_type=Path),
              default=Path("kinverify-report"), show_default=True,
              help="Folder for report.html, results.json and figures/.")
@click.option("--alpha", type=click.FloatRange(0, 1, min_open=True, max_open=True),
              default=0.01, show_default=True, help="Significance level of the tests.")
@click.option("--pdf", is_flag=True, help="Also print the report to report.pdf (headless "
                                          "Chromium).")
@_json_option
def verify(data: Path | None, gauge_file: Path | None, device_file: Path | None, out: Path,
           alpha: float, pdf: bool, as_json: bool) -> None:
    """The main job: verify the kinematics against a measurement campaign, write the report.

    With no DATA it runs on the embedded example: the paper's gauge study and coordinate
    measurements, and the default device.
    """
    from rich.progress import Progress, SpinnerColumn, TextColumn

    from .measurements import load_gauge_study, load_measurements
    from .report import build_report

    g = load_geometry(device_file)
    data_path = data or example_path(COORDINATES_FILE)
    gauge_path = gauge_file or (example_path(GAUGE_FILE) if data is None else None)
    m = load_measurements(data_path)
    gauge = load_gauge_study(gauge_path) if gauge_path else None
    labels = {
        "data_label": (str(data) if data else
                       f"embedded example: {COORDINATES_FILE} (paper Table 3)"),
        "gauge_label": (str(gauge_file) if gauge_file else
                        f"embedded example: {GAUGE_FILE} (paper Table 1)" if gauge_path else None),
        "device_label": f"{g.name}" + (f" ({device_file})" if device_file else " (built-in)"),
    }
    err = Console(stderr=True)
    with Progress(SpinnerColumn(), TextColumn("{task.description}"), console=err,
                  transient=True, disable=as_json or not err.is_terminal) as bar:
        task = bar.add_task("verifying", total=None)
        report = build_report(m, g, out, gauge=gauge, alpha=alpha,
                              progress=lambda s: bar.update(task, description=f"verify: {s}"),
                              **labels)
        pdf_path = None
        if pdf:
            bar.update(task, description="verify: printing to PDF")
            pdf_path = _print_pdf(report.html, out / "report.pdf")
    s = report.document["summary"]
    if as_json:
        _emit_json({"out": str(out), "report": str(report.html), "results": str(report.results),
                    "pdf": str(pdf_path) if pdf_path else None,
                    "figures": {k: str(v) for k, v in report.figures.items()}, "summary": s})
        return
    le = s["largest_error"]
    _out.print(f"[bold]kinverify verify[/bold]: {len(m)} observations of {len(m.points)} points "
               f"({labels['data_label']}); device: {labels['device_label']}")
    _out.print(f"  largest error {le['error']:.3f} mm at point {le['point']} (replicate "
               f"{le['replicate']}); mean {s['mean_error']:.3f} mm")
    _out.print(f"  significant at alpha = {alpha:g}: "
               f"{', '.join(s['significant']) if s['significant'] else 'none'}")
    if s["frame_share"] is not None:
        _out.print(f"  frame misalignment explains {s['frame_share']:.1%} of the mean-square "
                   f"error (rms after a best-fit frame {s['residual_rms_after_frame_fit']:.3f} mm)")
    _out.print(f"  tolerance bound: 99% of errors below {s['tolerance_bound']:.3f} mm "
               "(95% confidence)")
    _out.print(f"  wrote {report.html}, {report.results}, {len(report.figures)} figures in "
               f"{out / 'figures'}" + (f", {pdf_path}" if pdf_path else ""))


def _chromium() -> str | None:
    import shutil

    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        found = shutil.which(name)
        if found:
            return found
    return None


def _print_pdf(html: Path, pdf: Path) -> Path:
    """Print a page to PDF with headless Chromium, atomically."""
    import subprocess
    import tempfile

    from ._io import atomic_write_bytes

    exe = _chromium()
    if exe is None:
        raise click.ClickException("--pdf needs Chromium (chromium or google-chrome on PATH); "
                                   "none found: install it (Debian: apt-get install chromium)")
    with tempfile.TemporaryDirectory() as tmp:
        target = Path(tmp) / "report.pdf"
        cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
               "--disable-background-networking", "--disable-component-update",
               "--disable-sync", f"--user-data-dir={tmp}/profile", "--no-pdf-header-footer",
               f"--print-to-pdf={target}", html.resolve().as_uri()]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=180, check=False)
        if proc.returncode != 0 or not target.exists():
            last = (proc.stderr.strip().splitlines() or ["no output"])[-1]
            raise click.ClickException(f"Chromium could not print the PDF (exit "
                                       f"{proc.returncode}): {last}")
        return atomic_write_bytes(pdf, target.read_bytes())


# ------------------------------------------------------------------ verification statistics
_data_argument = click.argument("data", required=False, default=None,
                                type=click.Path(dir_okay=False, path_type=Path))


def _fmt(v: float | None, digits: int = 4) -> str:
    if v is None:
        return "-"
    return f"{v:.{digits}g}" if abs(v) < 1e-3 and v != 0 else f"{v:.{digits}f}"


def _p(v: float | None) -> str:
    return "-" if v is None else ("<0.001" if v < 0.001 else f"{v:.3f}")


@cli.command()
@_data_argument
@click.option("--confidence", type=click.FloatRange(0, 1, min_open=True, max_open=True),
              default=0.99, show_default=True, help="Level of the confidence row and verdict.")
@_json_option
def gauge(data: Path | None, confidence: float, as_json: bool) -> None:
    """Gauge study (paper Tables 1-2) of a gauge CSV; default: the embedded paper data."""
    from .measurements import load_gauge_study
    from .stats.gauge import gauge_study

    path = data or example_path(GAUGE_FILE)
    result = gauge_study(load_gauge_study(path), confidence=confidence)
    doc = result.as_dict()
    if as_json:
        _emit_json(doc)
        return
    t = Table(title=f"Gauge study: measured - actual, mm ({path.name})", title_justify="left")
    t.add_column("statistic")
    for d in result.distances:
        t.add_column(f"{d.name} ({d.actual:g})", justify="right")
    labels = [("mean", "Mean"), ("standard_error", "Standard error"), ("median", "Median"),
              ("mode", "Mode"), ("standard_deviation", "Standard deviation"),
              ("sample_variance", "Sample variance"), ("kurtosis", "Kurtosis"),
              ("skewness", "Skewness"), ("range", "Range"), ("minimum", "Minimum"),
              ("maximum", "Maximum"), ("sum", "Sum"), ("count", "Count"),
              ("confidence_level", f"Confidence level ({confidence:.1%})")]
    for key, label in labels:
        t.add_row(label, *[("#N/A" if doc[d.name][key] is None else
                            f"{doc[d.name][key]:.3f}") for d in result.distances])
    _out.print(t)
    for d in result.distances:
        _out.print(f"- {d.verdict()}")


@cli.command()
@_data_argument
@click.option("--alpha", type=click.FloatRange(0, 1, min_open=True, max_open=True),
              default=0.01, show_default=True, help="Significance level of the tests.")
@click.option("--coverage", type=click.FloatRange(0, 1, min_open=True, max_open=True),
              default=0.99, show_default=True, help="Coverage of the tolerance bound.")
@click.option("--confidence", type=click.FloatRange(0, 1, min_open=True, max_open=True),
              default=0.95, show_default=True, help="Confidence of the tolerance bound.")
@click.option("--lock", default="", metavar="DOFS",
              help="Registration DOFs held at zero, comma-separated (rx,ry,rz,tx,ty,tz).")
@click.option("--scale", is_flag=True, help="Let the registration fit a scale factor.")
@_json_option
def analyze(data: Path | None, alpha: float, coverage: float, confidence: float, lock: str,
            scale: bool, as_json: bool) -> None:
    """Verification statistics of a measurement CSV; default: the embedded paper data."""
    from .analysis import analyze as run_analysis
    from .measurements import load_measurements

    path = data or example_path(COORDINATES_FILE)
    locks = tuple(x.strip() for x in lock.split(",") if x.strip())
    a = run_analysis(load_measurements(path), alpha=alpha, coverage=coverage,
                     confidence=confidence, lock=locks, scale=scale)
    if as_json:
        _emit_json(a.as_dict())
        return
    _print_analysis(a, path)


def _print_analysis(a: Any, path: Path) -> None:
    s = a.error_stats
    _out.print(f"[bold]Verification statistics[/bold] of {path.name}: {s.count} observations "
               f"of {len(a.measurements.points)} points, {a.measurements.frame} frame, mm")
    _out.print(f"error: mean {s.mean:.3f}, sd {s.standard_deviation:.3f}, min {s.minimum:.3f}, "
               f"max {s.maximum:.3f}, range {s.range:.3f}")
    if a.regression is not None:
        t = Table(title="Regression of the error on the nominal coordinates",
                  title_justify="left")
        for c in ("term", "coef", "SE coef", "t", "p"):
            t.add_column(c, justify="right")
        for k, v in a.regression.terms.items():
            t.add_row(k, _fmt(v.coef), _fmt(v.se), f"{v.t:.2f}", _p(v.p))
        t.caption = (f"S = {a.regression.s:.6f}  R-sq = {a.regression.r_squared:.1%}  R-sq(adj) = "
                     f"{a.regression.r_squared_adj:.1%}  R-sq(pred) = "
                     f"{a.regression.r_squared_pred:.1%}")
        _out.print(t)
    if a.factorial is not None:
        t = Table(title="Factorial ANOVA (adjusted SS)", title_justify="left")
        for c in ("source", "DF", "SS", "MS", "F", "p"):
            t.add_column(c, justify="left" if c == "source" else "right")
        labels = {"model": "Model", "linear": "  Linear", "A": "    A", "B": "    B",
                  "interaction": "  2-Way Interactions", "AB": "    AB",
                  "curvature": "  Curvature", "error": "Error", "lack_of_fit": "  Lack-of-Fit",
                  "pure_error": "  Pure Error", "total": "Total"}
        for k, r in a.factorial.rows.items():
            t.add_row(labels[k], str(r.df), f"{r.ss:.4f}", f"{r.ms:.4f}",
                      "-" if r.f is None else f"{r.f:.2f}", _p(r.p))
        fa, fb = a.factorial.design.factors
        t.caption = (f"A = {fa}, B = {fb}; S = {a.factorial.s:.6f}  R-sq = "
                     f"{a.factorial.r_squared:.1%}")
        _out.print(t)
    if a.iso is not None:
        t = Table(title="ISO 9283 (commanded = nominal)", title_justify="left")
        for c in ("point", "n", "AP", "APx", "APy", "APz", "RP"):
            t.add_column(c, justify="right")
        for p, v in a.iso.items():
            t.add_row(p, str(v.n), f"{v.ap:.3f}", *[f"{c:+.3f}" for c in v.ap_xyz], f"{v.rp:.3f}")
        _out.print(t)
    if a.registration is not None:
        g = a.registration
        angle, axis = g.angle_axis
        se = g.standard_errors
        _out.print(
            "registration (nominal -> measured): rotation fixed-axis XYZ "
            + ", ".join(f"{k} {g.parameters[k]:+.3f}" + (f" +- {se[k]:.3f}" if k in se else "")
                        for k in ("rx", "ry", "rz"))
            + f" deg ({angle:.3f} deg about [{', '.join(f'{c:.3f}' for c in axis)}]); "
            + "translation " + ", ".join(f"{k} {g.parameters[k]:+.3f}" for k in ("tx", "ty", "tz"))
            + f" mm; scale {g.scale:.6f}; residual mean {g.after.mean():.3f}, max "
            f"{g.after.max():.3f} mm")
    tb = a.tolerance
    _out.print(f"tolerance bound ({tb.coverage:.0%} coverage, {tb.confidence:.0%} confidence): "
               f"{tb.bound:.3f} mm; observed maximum {tb.maximum:.3f} mm")
    for key, note in a.notes.items():
        _out.print(f"[dim]{key}: {note}[/dim]")
    _out.print("[bold]Conclusions[/bold]")
    for c in a.conclusions:
        _out.print(f"- {c}")


# ------------------------------------------------------------------ metrology
class _Triple(click.ParamType):
    """Three comma-separated numbers, e.g. ``--x1 -12.5,300,4``."""

    name = "X,Y,Z"

    def convert(self, value: Any, param: Any, ctx: Any) -> tuple[float, float, float]:
        if isinstance(value, tuple):
            return value
        parts = str(value).split(",")
        try:
            nums = tuple(float(v) for v in parts)
        except ValueError:
            nums = ()
        if len(nums) != 3 or not all(math.isfinite(v) for v in nums):
            self.fail(f"'{value}' is not three finite numbers x,y,z (mm)", param, ctx)
        return nums  # type: ignore[return-value]


_rapid_out_option = click.option(
    "--rapid-out", type=click.Path(dir_okay=False, path_type=Path), default=None,
    help="Also write the RAPID declaration to this file (atomically).")


def _vec3(v: Any, digits: int = 4) -> str:
    return "(" + ", ".join(f"{float(c):.{digits}f}" for c in v) + ")"


@cli.command()
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--name", default="tPointer", show_default=True, help="Name of the tooldata.")
@click.option("--mass", type=click.FloatRange(min=0, min_open=True), default=1.0,
              show_default=True, help="Tool mass for the tooldata's load, kg (not measured).")
@_rapid_out_option
@_json_option
def tcp(file: Path, name: str, mass: float, rapid_out: Path | None, as_json: bool) -> None:
    """TCP calibration (N-point method) from flange poses touching one fixed point.

    FILE: CSV with x,y,z,q1,q2,q3,q4 (flange poses in base, mm, RAPID quaternion), or a RAPID
    module whose robtargets were taught with tool0.
    """
    from ._io import atomic_write_text
    from .metrology.inputs import read_poses
    from .metrology.rapid import tooldata_declaration
    from .metrology.tcp import calibrate_tcp

    rec = read_poses(file)
    cal = calibrate_tcp(rec.rotations, rec.positions)
    decl = tooldata_declaration(name, cal.tcp, mass=mass)
    if rapid_out:
        atomic_write_text(rapid_out, decl + "\n")
    if as_json:
        _emit_json({"source": rec.source, "poses": list(rec.names)} | cal.as_dict()
                   | {"tooldata": decl})
        return
    _out.print(f"TCP calibration from {len(rec.names)} poses ({file.name})")
    _out.print(f"  tool offset in the flange frame: {_vec3(cal.tcp)} mm "
               f"(+- {_vec3(cal.standard_errors[:3])})")
    _out.print(f"  fixed point in the base frame:   {_vec3(cal.point)} mm")
    _out.print("  residual per pose (mm): " + ", ".join(
        f"{n} {e:.4f}" for n, e in zip(rec.names, cal.errors, strict=True)))
    _out.print(f"  mean error {cal.mean_error:.4f} mm, max {cal.max_error:.4f} mm; condition "
               f"number {cal.condition_number:.2f}; orientations up to "
               f"{cal.max_angle_deg:.1f} deg apart")
    _out.print(f"  {decl}")


@cli.command()
@click.argument("file", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option("--x1", type=_Triple(), help="Origin X1, base frame, mm.")
@click.option("--x2", type=_Triple(), help="Point X2 on the +x axis, mm.")
@click.option("--y1", type=_Triple(), help="Point Y1 towards +y, mm.")
@click.option("--name", default="wobjDevice", show_default=True, help="Name of the wobjdata.")
@_rapid_out_option
@_json_option
def frame(file: Path | None, x1: Any, x2: Any, y1: Any, name: str, rapid_out: Path | None,
          as_json: bool) -> None:
    """Work-object frame by the 3-point method (X1 origin, X2 on x, Y1 towards y).

    FILE: CSV (name,x,y,z) or RAPID module with positions named X1, X2 and Y1; or give
    --x1 --x2 --y1 directly.
    """
    from ._io import atomic_write_text
    from .metrology.inputs import read_points
    from .metrology.rapid import wobjdata_declaration
    from .metrology.workobject import workobject_from_points

    given = [v is not None for v in (x1, x2, y1)]
    if file is not None and any(given):
        raise click.UsageError("give FILE or --x1 --x2 --y1, not both")
    if file is not None:
        rec = read_points(file)
        x1, x2, y1 = (rec.position(n) for n in ("X1", "X2", "Y1"))
    elif not all(given):
        raise click.UsageError("give FILE, or all three of --x1 --x2 --y1")
    wo = workobject_from_points(x1, x2, y1)
    decl = wobjdata_declaration(name, wo.origin, wo.rapid_quaternion)
    if rapid_out:
        atomic_write_text(rapid_out, decl + "\n")
    if as_json:
        _emit_json(wo.as_dict() | {"wobjdata": decl})
        return
    d = wo.as_dict()
    _out.print("work-object frame (3-point method), base frame:")
    _out.print(f"  origin {_vec3(d['origin'])} mm")
    for axis in ("x_axis", "y_axis", "z_axis"):
        _out.print(f"  {axis[0]} axis {_vec3(d[axis], 6)}")
    _out.print(f"  quaternion (RAPID q1..q4, q1 scalar) {_vec3(d['quaternion_rapid'], 7)}")
    _out.print(f"  {decl}")


@cli.command(name="frame-check")
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--long", "long_side", type=click.FloatRange(min=0, min_open=True),
              default=152.4, show_default=True, help="Gauge side |P1P2|, mm.")
@click.option("--short", "short_side", type=click.FloatRange(min=0, min_open=True),
              default=41.275, show_default=True, help="Gauge side |P1P3|, mm.")
@click.option("--confidence", type=click.FloatRange(0, 1, min_open=True, max_open=True),
              default=0.99, show_default=True, help="Confidence of the bounds.")
@_json_option
def frame_check_cmd(file: Path, long_side: float, short_side: float, confidence: float,
                    as_json: bool) -> None:
    """Frame check with a rectangular gauge: predict the 4th corner from a frame on three.

    FILE: CSV (name,x,y,z) or RAPID module with the corners named P<corner>_<replicate>
    (P1_1, P2_1, P3_1, P4_1, P1_2, ...), base frame, mm.
    """
    import re

    from .errors import DatasetError
    from .metrology.artefact import frame_check
    from .metrology.inputs import read_points

    rec = read_points(file)
    groups: dict[int, dict[int, Any]] = {}
    for n, pos in zip(rec.names, rec.positions, strict=True):
        m = re.fullmatch(r"P([1-4])_(\d+)", n, re.IGNORECASE)
        if not m:
            raise DatasetError(f"position '{n}' is not named P<corner>_<replicate> "
                               "(e.g. P4_2)", path=rec.source)
        groups.setdefault(int(m.group(2)), {})[int(m.group(1))] = pos
    for rep, corners in sorted(groups.items()):
        missing = [f"P{c}_{rep}" for c in (1, 2, 3, 4) if c not in corners]
        if missing:
            raise DatasetError(f"replicate {rep} lacks {', '.join(missing)}", path=rec.source)
    reps = sorted(groups)
    data = np.array([[groups[r][c] for c in (1, 2, 3, 4)] for r in reps])
    fc = frame_check(data, long_side, short_side, confidence=confidence)
    if as_json:
        _emit_json({"replicates": reps} | fc.as_dict())
        return
    _out.print(f"frame check, gauge {long_side:g} x {short_side:g} mm, {len(reps)} replicates:")
    _out.print(f"  predicted P4 in the frame on P1, P2, P3: {_vec3(fc.predicted, 3)} mm")
    for r, p, e in zip(reps, fc.measured_in_frame, fc.errors, strict=True):
        _out.print(f"  replicate {r}: measured P4 {_vec3(p, 3)} mm, error {e:.4f} mm")
    _out.print(f"  mean error {fc.mean:.4f} mm, sd {fc.sd:.4f}; {confidence:.0%} upper bound of "
               f"the mean {fc.mean_upper:.4f} mm; 99 % of checks below "
               f"{fc.tolerance_upper:.4f} mm ({confidence:.0%} confidence)")


@cli.command(name="repeatability")
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--threshold", type=click.FloatRange(min=0, min_open=True), default=None,
              help="Pass if RP <= this, mm (the paper claims 0.05).")
@_json_option
def repeatability_cmd(file: Path, threshold: float | None, as_json: bool) -> None:
    """Repeatability (ISO 9283 RP) of repeated approaches to one point.

    FILE: CSV (x,y,z) or RAPID module; every recorded position is one approach.
    """
    from .metrology.inputs import read_points
    from .metrology.repeatability import repeatability

    rec = read_points(file)
    r = repeatability(rec.positions, threshold=threshold)
    if as_json:
        _emit_json({"source": rec.source} | r.as_dict())
        return
    verdict = "" if r.passed is None else (
        f"; {'PASS' if r.passed else 'FAIL'} against {threshold:g} mm")
    _out.print(f"repeatability of {r.n} approaches ({file.name}): RP = {r.rp:.4f} mm "
               f"(mean distance {r.l_mean:.4f}, S_l {r.l_sd:.4f}){verdict}")
    _out.print(f"  barycentre {_vec3(r.barycentre)} mm; spread 3s per axis "
               f"{_vec3(r.spread_xyz)} mm")


# ------------------------------------------------------------------ driving the device
class _Pair(click.ParamType):
    """Two comma-separated numbers, e.g. ``--joint -2.5,-9``."""

    name = "A,B"

    def convert(self, value: Any, param: Any, ctx: Any) -> tuple[float, float]:
        if isinstance(value, tuple):
            return value
        try:
            nums = tuple(float(v) for v in str(value).split(","))
        except ValueError:
            nums = ()
        if len(nums) != 2 or not all(math.isfinite(v) for v in nums):
            self.fail(f"'{value}' is not two finite numbers a,b", param, ctx)
        return nums  # type: ignore[return-value]


@cli.command()
@click.argument("path", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="Setpoints CSV to write.")
@click.option("--joint", type=_Pair(), default=None, metavar="X,Z",
              help="Joint location from the vision station, mm, in the path's frame (adapts a "
                   "template).")
@click.option("--scale", type=click.FloatRange(min=0, min_open=True), default=1.0,
              show_default=True, help="Size scale of the bird (adapts a template).")
@click.option("--frame", type=click.Choice(["home", "device"]), default="home",
              show_default=True, help="Frame of a CSV path's coordinates.")
@click.option("--profile", type=click.Choice(["s-curve", "trapezoid"]), default="s-curve",
              show_default=True, help="Speed profile along the path.")
@click.option("--speed", type=click.FloatRange(min=0, min_open=True), default=40.0,
              show_default=True, help="Speed limit along the path, mm/s.")
@click.option("--accel", type=click.FloatRange(min=0, min_open=True), default=400.0,
              show_default=True, help="Acceleration limit along the path, mm/s^2.")
@click.option("--jerk", type=click.FloatRange(min=0, min_open=True), default=4000.0,
              show_default=True, help="Jerk limit (S-curve), mm/s^3.")
@click.option("--rate", type=click.FloatRange(min=0, min_open=True), default=1000.0,
              show_default=True, help="Control rate, Hz.")
@_device_option
@_json_option
def plan(path: Path | None, out: Path, joint: Any, scale: float, frame: str, profile: str,
         speed: float, accel: float, jerk: float, rate: float, device_file: Path | None,
         as_json: bool) -> None:
    """Turn a cutting path into encoder setpoints at the control rate.

    PATH: a TOML or CSV path (see docs); with none, the embedded joint-cut template. The
    setpoints CSV has t (s), x, z (blade centre, device frame, mm), theta1, theta2 (rad),
    r1, r2 (mm), E1, E2 (whole counts). The blade stops at every corner of the path.
    """
    from .device import load_device
    from .motion.paths import load_path
    from .motion.profiles import chain
    from .motion.setpoints import check_path, plan_setpoints, write_setpoints

    dev = load_device(device_file)
    cut = load_path(path or example_path(JOINT_CUT_FILE), frame=frame)
    if cut.template:
        if joint is None and path is not None:
            raise click.UsageError(f"{path} is a template (relative to its reference point): "
                                   "give --joint X,Z (and --scale S) to place it on a bird")
        cut = cut.adapted(joint or (0.0, 0.0), scale)
    elif joint is not None or scale != 1.0:
        cut = cut.adapted(joint if joint is not None else cut.reference, scale)
    check_path(dev, cut)
    motion = chain(cut.pieces(), profile, speed, accel, jerk)
    sp = plan_setpoints(dev, cut, motion, rate=rate)
    write_setpoints(sp, out)
    doc = {"path": str(path or example_path(JOINT_CUT_FILE)), "out": str(out),
           "frame": cut.frame, "length_mm": cut.length, "corners": len(cut.corners()),
           "profile": profile, "limits_checked": dev.limits is not None} | sp.summary()
    if as_json:
        _emit_json(doc)
        return
    _out.print(f"plan: {cut.length:.2f} mm path ({len(cut.segments)} segments, stopping at "
               f"{len(cut.corners())} corners), {profile} profile, {doc['duration_s']:.3f} s, "
               f"{doc['samples']} setpoints at {rate:g} Hz")
    _out.print(f"  E1 in [{doc['e1_range'][0]}, {doc['e1_range'][1]}], E2 in "
               f"[{doc['e2_range'][0]}, {doc['e2_range'][1]}] counts; peak actuator speed "
               f"{doc['max_speed'][0]:.1f}, {doc['max_speed'][1]:.1f} mm/s; peak acceleration "
               f"{doc['max_acceleration'][0]:.0f}, {doc['max_acceleration'][1]:.0f} mm/s^2"
               + ("" if dev.limits else " (no [limits] in the device file: not checked)"))
    _out.print(f"  wrote {out}")


@cli.command()
@click.argument("setpoints", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--out", type=click.Path(file_okay=False, path_type=Path),
              default=Path("kinverify-servo"), show_default=True,
              help="Folder for servo.csv and the figures.")
@click.option("--hold", type=click.FloatRange(min=0), default=0.2, show_default=True,
              help="Seconds to hold the last setpoint (to see the settling).")
@_device_option
@_json_option
def simulate(setpoints: Path, out: Path, hold: float, device_file: Path | None,
             as_json: bool) -> None:
    """Simulate the servos following a setpoints CSV: actual counts and tracking error."""
    import io

    from ._io import atomic_write_text
    from .device import load_device
    from .figures import save_figure, servo_counts_figure, servo_path_figure
    from .motion.servo import simulate_servo
    from .motion.setpoints import read_setpoints
    from .workspace import workspace

    dev = load_device(device_file)
    sp = read_setpoints(setpoints)
    run = simulate_servo(dev, sp.t, sp.counts, hold=hold)
    buf = io.StringIO()
    buf.write("t,E1_desired,E2_desired,E1_actual,E2_actual,V1,V2\n")
    for k in range(len(run.t)):
        buf.write(f"{run.t[k]:.6f},{run.desired[k, 0]},{run.desired[k, 1]},{run.actual[k, 0]},"
                  f"{run.actual[k, 1]},{run.voltage[k, 0]:.6f},{run.voltage[k, 1]:.6f}\n")
    atomic_write_text(out / "servo.csv", buf.getvalue())
    figures = {}
    outline = workspace(dev.geometry, edge_points=150, grid=5).boundary
    for name, fig in (("servo_counts", servo_counts_figure(run)),
                      ("servo_path", servo_path_figure(run, dev.geometry, outline))):
        figures[name] = str(save_figure(fig, out / f"{name}.png"))
        save_figure(fig, out / f"{name}.svg")
    stats = run.statistics()
    if as_json:
        _emit_json({"setpoints": str(setpoints), "out": str(out), "samples": len(run.t),
                    "hold_s": run.hold, "figures": figures} | stats)
        return
    mx, rms, ss = (stats[k] for k in ("max_abs_error_counts", "rms_error_counts",
                                      "steady_state_error_counts"))
    _out.print(f"simulate: {len(sp.t)} setpoints + {run.hold:g} s hold at {run.rate:g} Hz")
    for i in range(2):
        _out.print(f"  actuator {i + 1}: max |error| {mx[i]:.0f} counts, rms {rms[i]:.2f}, "
                   f"steady state {ss[i]} counts; saturated {stats['saturated_share'][i]:.1%} "
                   "of the time")
    _out.print(f"  wrote {out / 'servo.csv'}, {', '.join(figures.values())}")


@cli.command()
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="Plan CSV to write (refused if it exists, unless --force).")
@click.option("--replicates", type=click.IntRange(min=2), default=5, show_default=True,
              help="Runs per corner.")
@click.option("--center", type=click.IntRange(min=0), default=None,
              help="Runs at the centre (default: as many as --replicates).")
@click.option("--seed", type=int, default=0, show_default=True,
              help="Seed of the randomized run order.")
@click.option("--margin", type=click.FloatRange(min=0), default=5.0, show_default=True,
              help="Actuator stroke kept free at each limit when levels are chosen, mm.")
@click.option("--x-levels", type=_Pair(), default=None, metavar="LOW,HIGH",
              help="Levels of x, mm, home frame (default: chosen inside the workspace).")
@click.option("--z-levels", type=_Pair(), default=None, metavar="LOW,HIGH",
              help="Levels of z, mm, home frame.")
@click.option("--force", is_flag=True, help="Overwrite an existing plan file.")
@_device_option
@_json_option
def design(out: Path, replicates: int, center: int | None, seed: int, margin: float,
           x_levels: Any, z_levels: Any, force: bool, device_file: Path | None,
           as_json: bool) -> None:
    """Design a randomized 2^2 factorial measurement campaign with centre points."""
    from .motion.design import design_campaign, write_plan

    if out.exists() and not force:
        raise click.ClickException(f"{out} exists (it may hold measurements): choose another "
                                   "--out, or pass --force to overwrite it")
    g = load_geometry(device_file)
    p = design_campaign(g, replicates=replicates, center=center, seed=seed, margin=margin,
                        x_levels=x_levels, z_levels=z_levels)
    write_plan(p, out)
    doc = {"out": str(out)} | p.summary()
    if as_json:
        _emit_json(doc)
        return
    _out.print(f"design: {doc['runs']} runs in random order (seed {seed}); x levels "
               f"{p.x_levels[0]:g}, {p.x_levels[1]:g} mm, z levels {p.z_levels[0]:g}, "
               f"{p.z_levels[1]:g} mm (home frame)")
    _out.print(f"  wrote {out}: command e1, e2 in run order, then fill in measured_x, "
               "measured_y, measured_z and run kinverify analyze on it")


# ------------------------------------------------------------------ entry point
def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; map every bad input to one line on stderr and exit code 2."""
    args = list(sys.argv[1:] if argv is None else argv)
    fail: Callable[[str], int] = _fail
    try:
        cli.main(args=args, prog_name="kinverify", standalone_mode=False)
    except click.exceptions.Exit as e:
        return int(e.exit_code)
    except click.exceptions.Abort:
        return fail("aborted")
    except click.UsageError as e:
        hint = f" (try 'kinverify {e.ctx.info_name} --help')" if e.ctx and e.ctx.parent else ""
        return fail(f"{e.format_message()}{hint}")
    except click.ClickException as e:
        return fail(e.format_message())
    except KinverifyError as e:
        return fail(str(e))
    return 0


def _fail(message: str) -> int:
    click.echo(f"kinverify: error: {' '.join(message.split())}", err=True)
    return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
