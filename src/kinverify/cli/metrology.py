"""Metrology commands: tcp, frame, frame-check, repeatability."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from ._common import (
    FloatRange,
    InputFile,
    OutputFile,
    Triple,
    console,
    emit_json,
    force_option,
    json_option,
    refuse_existing,
)

_rapid_out_option = click.option(
    "--rapid-out", type=OutputFile(), default=None,
    help="Also write the RAPID declaration to this file, as a module a controller loads "
         "(MODULE ... ENDMODULE; atomically; refused if it exists, unless --force).")


def _vec3(v: Any, digits: int = 4) -> str:
    return "(" + ", ".join(f"{float(c):.{digits}f}" for c in v) + ")"


@click.command()
@click.argument("file", type=InputFile())
@click.option("--name", default="tPointer", show_default=True, help="Name of the tooldata.")
@click.option("--mass", type=FloatRange(0.001, 1e4), default=1.0,
              show_default=True, help="Tool mass for the tooldata's load, kg (not measured).")
@_rapid_out_option
@force_option
@json_option
def tcp(file: Path, name: str, mass: float, rapid_out: Path | None, force: bool,
        as_json: bool) -> None:
    """TCP calibration (N-point method) from flange poses touching one fixed point.

    FILE: CSV with x,y,z,q1,q2,q3,q4 (flange poses in base, mm, RAPID quaternion), or a RAPID
    module whose robtargets were taught with tool0.

    Example: kinverify tcp examples/tcp_poses.mod --rapid-out pointer.mod
    """
    from .._io import atomic_write_text
    from .._version import __version__
    from ..metrology.inputs import read_poses
    from ..metrology.rapid import rapid_module, tooldata_declaration
    from ..metrology.tcp import calibrate_tcp

    refuse_existing(rapid_out, force, "--rapid-out")   # before the work, not after it
    rec = read_poses(file)
    cal = calibrate_tcp(rec.orientations, rec.positions)
    decl = tooldata_declaration(name, cal.tcp, mass=mass)
    if rapid_out:
        atomic_write_text(rapid_out, rapid_module(
            rapid_out, [decl], f"kinverify {__version__} tcp: {len(rec.names)} poses of "
            f"{file.name}; the load (mass {mass:g} kg) is not measured"))
    if as_json:
        emit_json({"source": rec.source, "poses": list(rec.names)} | cal.as_dict()
                   | {"tooldata": decl})
        return
    console.print(f"TCP calibration from {len(rec.names)} poses ({file.name})")
    console.print(f"  tool offset in the flange frame: {_vec3(cal.tcp)} mm "
               f"(+- {_vec3(cal.standard_errors[:3])})")
    console.print(f"  fixed point in the base frame:   {_vec3(cal.point)} mm")
    console.print("  residual per pose (mm): " + ", ".join(
        f"{n} {e:.4f}" for n, e in zip(rec.names, cal.errors, strict=True)))
    console.print(f"  mean error {cal.mean_error:.4f} mm, max {cal.max_error:.4f} mm; condition "
               f"number {cal.condition_number:.2f}; orientations up to "
               f"{cal.max_angle_deg:.1f} deg apart")
    console.print(f"  {decl}")


@click.command()
@click.argument("file", required=False, type=InputFile())
@click.option("--x1", type=Triple(), help="Origin X1, base frame, mm.")
@click.option("--x2", type=Triple(), help="Point X2 on the +x axis, mm.")
@click.option("--y1", type=Triple(), help="Point Y1 towards +y, mm.")
@click.option("--name", default="wobjDevice", show_default=True, help="Name of the wobjdata.")
@_rapid_out_option
@force_option
@json_option
def frame(file: Path | None, x1: Any, x2: Any, y1: Any, name: str, rapid_out: Path | None,
          force: bool,
          as_json: bool) -> None:
    """Work-object frame by the 3-point method (X1 origin, X2 on x, Y1 towards y).

    FILE: CSV (name,x,y,z) or RAPID module with positions named X1, X2 and Y1; or give
    --x1 --x2 --y1 directly.

    Example: kinverify frame examples/wobj_points.csv

    Example: kinverify frame --x1 0,0,0 --x2 100,0,0 --y1 0,50,0
    """
    from .._io import atomic_write_text
    from .._version import __version__
    from ..metrology.inputs import read_points
    from ..metrology.rapid import rapid_module, wobjdata_declaration
    from ..metrology.workobject import workobject_from_points

    refuse_existing(rapid_out, force, "--rapid-out")   # before the work, not after it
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
        atomic_write_text(rapid_out, rapid_module(
            rapid_out, [decl], f"kinverify {__version__} frame: 3-point method"))
    if as_json:
        emit_json(wo.as_dict() | {"wobjdata": decl})
        return
    d = wo.as_dict()
    console.print("work-object frame (3-point method), base frame:")
    console.print(f"  origin {_vec3(d['origin'])} mm")
    for axis in ("x_axis", "y_axis", "z_axis"):
        console.print(f"  {axis[0]} axis {_vec3(d[axis], 6)}")
    console.print(f"  quaternion (RAPID q1..q4, q1 scalar) {_vec3(d['quaternion_rapid'], 7)}")
    console.print(f"  {decl}")


@click.command(name="frame-check")
@click.argument("file", type=InputFile())
@click.option("--long", "long_side", type=FloatRange(0, 1e4, min_open=True),
              default=152.4, show_default=True, help="Gauge side |P1P2|, mm.")
@click.option("--short", "short_side", type=FloatRange(0, 1e4, min_open=True),
              default=41.275, show_default=True, help="Gauge side |P1P3|, mm.")
@click.option("--confidence", type=FloatRange(0, 1, min_open=True, max_open=True),
              default=0.99, show_default=True, help="Confidence of the bounds.")
@json_option
def frame_check_cmd(file: Path, long_side: float, short_side: float, confidence: float,
                    as_json: bool) -> None:
    """Frame check with a rectangular gauge: predict the 4th corner from a frame on three.

    FILE: CSV (name,x,y,z) or RAPID module with the corners named P<corner>_<replicate>
    (P1_1, P2_1, P3_1, P4_1, P1_2, ...), base frame, mm.

    Example: kinverify frame-check examples/gauge_corners.csv
    """
    from ..metrology.artefact import frame_check, gauge_corners_from_names
    from ..metrology.inputs import read_points

    rec = read_points(file)
    reps, data = gauge_corners_from_names(rec.names, rec.positions, source=rec.source)
    fc = frame_check(data, long_side, short_side, confidence=confidence)
    if as_json:
        emit_json({"replicates": reps} | fc.as_dict())
        return
    console.print(f"frame check, gauge {long_side:g} x {short_side:g} mm, {len(reps)} replicates:")
    console.print(f"  predicted P4 in the frame on P1, P2, P3: {_vec3(fc.predicted, 3)} mm")
    for r, p, e in zip(reps, fc.measured_in_frame, fc.errors, strict=True):
        console.print(f"  replicate {r}: measured P4 {_vec3(p, 3)} mm, error {e:.4f} mm")
    console.print(f"  mean error {fc.mean:.4f} mm, sd {fc.sd:.4f}; {confidence:.0%} upper bound of "
               f"the mean {fc.mean_upper:.4f} mm; 99 % of checks below "
               f"{fc.tolerance_upper:.4f} mm ({confidence:.0%} confidence)")


@click.command(name="repeatability")
@click.argument("file", type=InputFile())
@click.option("--threshold", type=FloatRange(min=0, min_open=True), default=None,
              help="Pass if RP <= this, mm (the paper claims 0.05).")
@json_option
def repeatability_cmd(file: Path, threshold: float | None, as_json: bool) -> None:
    """Repeatability (ISO 9283 RP) of repeated approaches to one point.

    FILE: CSV (x,y,z) or RAPID module; every recorded position is one approach.

    Example: kinverify repeatability examples/repeatability.csv --threshold 0.05
    """
    from ..metrology.inputs import read_points
    from ..metrology.repeatability import repeatability

    rec = read_points(file)
    r = repeatability(rec.positions, threshold=threshold)
    if as_json:
        emit_json({"source": rec.source} | r.as_dict())
        return
    verdict = "" if r.passed is None else (
        f"; {'PASS' if r.passed else 'FAIL'} against {threshold:g} mm")
    console.print(f"repeatability of {r.n} approaches ({file.name}): RP = {r.rp:.4f} mm "
               f"(mean distance {r.l_mean:.4f}, S_l {r.l_sd:.4f}){verdict}")
    console.print(f"  barycentre {_vec3(r.barycentre)} mm; spread 3s per axis "
               f"{_vec3(r.spread_xyz)} mm")


