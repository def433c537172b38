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
from .examples import paper_targets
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
    from .workspace import workspace

    g = load_geometry(device_file)
    ws = workspace(g, edge_points=200, grid=41)
    doc = g.as_dict() | {"workspace_area_mm2": ws.area,
                         "workspace_bbox_device": [list(ws.bbox[0]), list(ws.bbox[1])]}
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
    t.add_row("workspace area", f"{ws.area:.1f}", "mm^2")
    (x0, z0), (x1, z1) = ws.bbox
    t.add_row("workspace x", f"[{x0:.2f}, {x1:.2f}]", "device frame, mm")
    t.add_row("workspace z", f"[{z0:.2f}, {z1:.2f}]", "device frame, mm")
    _out.print(t)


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
@_device_option
@_json_option
def verify(device_file: Path | None, as_json: bool) -> None:
    """Run the kinematics on the embedded example (the paper's Table 3 targets).

    For now a kinematics check: each target (home frame) goes through the inverse
    kinematics to whole encoder counts, and back through the forward kinematics;
    the table shows the commands and the quantization error of whole counts. The
    statistical verification of measured points is not built yet.
    """
    g = load_geometry(device_file)
    targets = paper_targets()
    xs = np.array([t.x for t in targets])
    zs = np.array([t.z for t in targets])
    p = inverse(g, xs, zs, frame="home")
    back = forward(g, counts=(p.e1_whole, p.e2_whole))
    err = np.hypot(*(back.c_home - np.stack([xs, zs], axis=-1)).T)
    rows = []
    for i, t in enumerate(targets):
        rows.append({
            "point": t.point, "role": t.role, "description": t.description,
            "target_home": [t.x, t.z], "theta1_deg": float(p.theta1_deg[i]),
            "theta2_deg": float(p.theta2_deg[i]), "r1_mm": float(p.r1[i]),
            "r2_mm": float(p.r2[i]), "e1_whole": int(p.e1_whole[i]),
            "e2_whole": int(p.e2_whole[i]), "fk_of_whole_counts_home": back.c_home[i].tolist(),
            "quantization_error_um": float(err[i] * 1000.0),
        })
    if as_json:
        _emit_json({"device": g.name, "targets": rows})
        return
    t = Table(title="kinverify verify: kinematics on the embedded example (paper Table 3 "
                    f"targets, home frame); {_device_note(g, device_file)}", title_justify="left")
    for col in ("point", "role", "x, z (mm)", "theta1, theta2 (deg)", "r1, r2 (mm)",
                "E1, E2 (counts)", "FK(whole counts) error (um)"):
        t.add_column(col, justify="right" if col != "role" else "left")
    for r in rows:
        t.add_row(r["point"], r["role"], "{:.3f}, {:.3f}".format(*r["target_home"]),
                  f"{r['theta1_deg']:.4f}, {r['theta2_deg']:.4f}",
                  f"{r['r1_mm']:.4f}, {r['r2_mm']:.4f}", f"{r['e1_whole']}, {r['e2_whole']}",
                  f"{r['quantization_error_um']:.3f}")
    _out.print(t)
    _out.print(f"Largest position error from rounding to whole counts: {err.max() * 1000:.3f} um "
               f"(kappa = {g.kappa1:g}, {g.kappa2:g} mm/count).")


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
