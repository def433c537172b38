"""The columnar measurement reader against the row-by-row reference reader, and the grouping
every per-point analysis shares (issue 14, item 3)."""

from __future__ import annotations

import csv
import gc
import io
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinverify.campaign import files
from kinverify.campaign.files import load_measurements
from kinverify.campaign.records import Grouping, MeasurementSet
from kinverify.csvfile import collector_paused, iter_table
from kinverify.errors import DatasetError
from kinverify.metrology.repeatability import spread
from kinverify.verification.stats.iso9283 import iso9283


def _campaign_text(rng: np.random.Generator, n_points: int, reps: int, *, inputs: bool,
                   run_order: bool, description: bool, frame: str | None, spaces: bool,
                   unmeasured: bool = False) -> str:
    cols = ["point", "role", "replicate", "nominal_x", "nominal_y", "nominal_z", "measured_x",
            "measured_y", "measured_z"]
    cols += ["e1", "e2"] * inputs + ["run_order"] * run_order + ["description"] * description
    cols += ["frame"] * (frame is not None)
    nominal = rng.uniform(-50, 50, (n_points, 3)).round(3)
    rows = []
    order = rng.permutation(n_points * reps) + 1
    for r in range(reps):
        for k in range(n_points):
            measured = nominal[k] + rng.normal(0, 0.2, 3)
            cells = [f"P{k}", ["corner", "Centre", "other"][k % 3], str(r + 1),
                     *(f"{v:.3f}" for v in nominal[k]),
                     *(("", "", "") if unmeasured and k % 4 == 0 else
                       (f"{v:.4f}" for v in measured))]
            if inputs:
                cells += ["" if k == 1 else f"{rng.uniform(-9000, 9000):.1f}", f"{k * 10}"]
            if run_order:
                cells.append(str(order[r * n_points + k]))
            if description:
                cells.append(f"rep {r}" if k % 2 else "")
            if frame is not None:
                cells.append(frame)
            rows.append(cells)
    buf = io.StringIO()
    buf.write("# a comment line\n" + ",".join(cols) + "\n")
    writer = csv.writer(buf, lineterminator="\n")
    for i, cells in enumerate(rows):
        if spaces and i % 3 == 0:
            buf.write(", ".join(f" {c} " for c in cells) + "\n")
        elif i % 5 == 0:
            writer.writerow([f"{c}" for c in cells])  # csv quotes nothing here: plain
            buf.write("\n")  # a blank line, skipped
        else:
            buf.write(",".join(f'"{c}"' if j == 0 and i % 7 == 0 else c
                               for j, c in enumerate(cells)) + "\n")
    return buf.getvalue()


def _layout(path: Path, unmeasured: bool):
    header, _, src = iter_table(path)
    col = {name: header.index(name) for name in header}
    return files._Layout(col, files.DEFAULT_INPUTS if "e1" in col else (), unmeasured, src)


def _fast(path: Path, *, unmeasured: bool = False):
    """The columnar reader's result (None: it leaves the file to the reference reader)."""
    return files._read_columns(iter_table(path)[1], _layout(path, unmeasured))


def _both(path: Path, *, unmeasured: bool = False):
    """The columnar and the reference reader's results on one file."""
    fast = _fast(path, unmeasured=unmeasured)
    return fast, files._read_rows(iter_table(path)[1], _layout(path, unmeasured))


def _assert_same(fast, reference) -> None:
    assert fast is not None
    points, roles, desc, frame0, table = fast
    assert (points, roles, desc, frame0) == reference[:4]
    np.testing.assert_array_equal(table, reference[4])  # NaN where the reference has NaN


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_points=st.integers(1, 9), reps=st.integers(1, 4),
       inputs=st.booleans(), run_order=st.booleans(), description=st.booleans(),
       frame=st.sampled_from([None, "home", "device"]), spaces=st.booleans())
def test_columnar_reader_gives_the_reference_result(tmp_path_factory, seed, n_points, reps,
                                                    inputs, run_order, description, frame,
                                                    spaces):
    rng = np.random.default_rng(seed)
    path = tmp_path_factory.mktemp("c") / "campaign.csv"
    path.write_text(_campaign_text(rng, n_points, reps, inputs=inputs, run_order=run_order,
                                   description=description, frame=frame, spaces=spaces))
    _assert_same(*_both(path))


def test_columnar_reader_reads_a_plan_and_chunks(tmp_path, monkeypatch):
    monkeypatch.setattr(files, "_CHUNK", 7)   # many chunks, points spread over them
    path = tmp_path / "plan.csv"
    path.write_text(_campaign_text(np.random.default_rng(3), 13, 3, inputs=True,
                                   run_order=True, description=True, frame="home",
                                   spaces=False, unmeasured=True))
    fast, reference = _both(path, unmeasured=True)
    _assert_same(fast, reference)
    assert np.isnan(fast[4][:, 6]).sum() == 12   # 4 of 13 points unmeasured, 3 replicates


@pytest.mark.parametrize(("change", "same_result"), [
    # what both readers accept (a nominal drift below 1e-9 mm), or the columnar reader
    # leaves to the reference reader, which accepts it ('' and 'home' are one frame)
    (lambda t: t.replace("0.000,", "0.0000000001,", 1), True),
    (lambda t: t.replace(",home\n", ",\n", 1), True),
    # and what the reference reader refuses
    (lambda t: t.replace(",1,", ",1_0,", 1), False),
    (lambda t: t.replace(",2,", ",2.5,", 1), False),
    (lambda t: t.replace("corner", "edge", 1), False),
    (lambda t: t.replace(",home\n", ",device\n", 1), False),
])
def test_columnar_reader_leaves_doubt_to_the_reference(tmp_path, change, same_result):
    text = ("point,role,replicate,nominal_x,nominal_y,nominal_z,measured_x,measured_y,"
            "measured_z,frame\n"
            "A,corner,1,1.000,0.000,2.000,1.1,0.1,2.1,home\n"
            "B,center,1,5.000,0.000,6.000,5.1,0.1,6.1,home\n"
            "A,corner,2,1.000,0.000,2.000,1.2,0.0,2.0,home\n"
            "B,center,2,5.000,0.000,6.000,5.0,0.2,6.2,home\n")
    path = tmp_path / "c.csv"
    path.write_text(change(text))
    fast, reference = None, None
    try:
        fast, reference = _both(path)
    except DatasetError:
        assert not same_result
        assert _fast(path) is None   # the columnar reader declined; the reference refused
        with pytest.raises(DatasetError):
            load_measurements(path)
        return
    assert same_result
    if fast is not None:
        _assert_same(fast, reference)
    m = load_measurements(path)
    np.testing.assert_array_equal(m.nominal, reference[4][:, 3:6])
    assert m.frame == "home" and len(m) == 4


def test_reader_pauses_the_collector_and_restores_it(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("point,role,replicate,nominal_x,nominal_y,nominal_z,measured_x,measured_y,"
                    "measured_z\nA,corner,x,1,0,2,1,0,2\n")
    assert gc.isenabled()
    with pytest.raises(DatasetError, match="'x' is not a number"):
        load_measurements(path)
    assert gc.isenabled()
    gc.disable()
    try:
        with collector_paused():
            pass
        assert not gc.isenabled()   # a caller's choice is kept
    finally:
        gc.enable()


@settings(max_examples=200, deadline=None)
@given(st.lists(st.text(alphabet=st.characters(blacklist_categories=("Cs",),
                                              blacklist_characters='"\x00\r\n\x0b\x0c'
                                                                  "\x1c\x1d\x1e\x85\u2028\u2029"),
                        max_size=8), min_size=1, max_size=6))
def test_plain_lines_split_as_csv_splits_them(tmp_path_factory, cells):
    line = ",".join(cells)
    if not line.strip() or line.lstrip().startswith("#"):
        return
    path = tmp_path_factory.mktemp("s") / "t.csv"
    path.write_text(f"h\n{line}\n", encoding="utf-8")
    expected = [c.strip() for c in next(csv.reader([line]))]
    _, rows, _ = iter_table(path)
    try:
        _, got = next(rows)
    except DatasetError:   # a cell count unlike the header's: the same for both splits
        assert len(expected) != 1
        return
    assert got == expected


# ------------------------------------------------------------------ the grouping
def test_grouping_in_order_of_appearance_with_sums():
    keys = ["b", "a", "b", "c", "a", "b"]
    values = np.arange(12.0).reshape(6, 2)
    g = Grouping.of(keys)
    assert g.names == ("b", "a", "c")
    assert g.code.tolist() == [0, 1, 0, 2, 1, 0]
    assert g.counts.tolist() == [3, 2, 1]
    for k, name in enumerate(g.names):
        rows = [i for i, key in enumerate(keys) if key == name]
        assert g.order[g.bounds[k]:g.bounds[k + 1]].tolist() == rows
        np.testing.assert_allclose(g.sums(values)[k], values[rows].sum(axis=0))
        np.testing.assert_allclose(g.means(values)[k], values[rows].mean(axis=0))
    assert Grouping.of([]).sums(np.zeros((0, 3))).shape == (0, 3)


def test_iso9283_in_one_pass_equals_it_point_by_point():
    rng = np.random.default_rng(8)
    n_points, reps = 40, 6
    idx = rng.permutation(np.repeat(np.arange(n_points), reps))
    nominal = rng.uniform(-30, 30, (n_points, 3))[idx]
    measured = nominal + rng.normal(0.3, 0.2, nominal.shape)
    m = MeasurementSet.from_arrays([f"P{k}" for k in idx], ["corner"] * len(idx), nominal,
                                   measured)
    got = iso9283(m)
    assert list(got) == m.points
    for p, s in got.items():
        k = m.indices(p)
        bary, dist, s_l, axes = spread(m.measured[k])   # ISO 9283 by hand, one point
        assert s.n == len(k) == reps
        assert s.ap == pytest.approx(math.dist(bary, m.nominal[k[0]]), rel=1e-12)
        assert s.rp == pytest.approx(dist.mean() + 3 * s_l, rel=1e-12)
        assert s.spread_xyz == pytest.approx(tuple(axes), rel=1e-12)
        assert s.barycentre == pytest.approx(tuple(bary), rel=1e-12)


def test_derived_properties_are_computed_once():
    """Issue 15: a property a loop reads per observation must not rebuild its array each time."""
    from kinverify.campaign.files import load_gauge_study
    from kinverify.examples import example_path

    m = load_measurements(example_path("paper_coordinate_measurements.csv"))
    for name in ("grouping", "errors", "order"):
        assert getattr(m, name) is getattr(m, name), name
    assert m.grouping.counts is m.grouping.counts
    np.testing.assert_array_equal(m.order, np.arange(1, len(m) + 1))   # no run_order column
    study = load_gauge_study(example_path("paper_gauge_study.csv"))
    assert study.deviations is study.deviations
    np.testing.assert_array_equal(study.deviations, study.measured - study.actual)


@pytest.mark.parametrize("cell", ["inf", "-inf", "Infinity", "1e999"])
def test_an_infinite_commanded_input_is_refused_by_both_readers(tmp_path, cell):
    path = tmp_path / "c.csv"
    path.write_text("point,role,replicate,nominal_x,nominal_y,nominal_z,measured_x,measured_y,"
                    "measured_z,e1,e2\nA,corner,1,1,0,2,1.1,0,2,100,200\n"
                    f"A,corner,2,1,0,2,1.2,0,2,{cell},200\n")
    assert _fast(path) is None
    with pytest.raises(DatasetError, match=r"line 3, column e1: .* is not a finite number"):
        load_measurements(path)


def test_a_repeated_run_order_names_the_repeat_and_the_line_it_repeats(tmp_path):
    path = tmp_path / "c.csv"
    path.write_text("point,role,replicate,nominal_x,nominal_y,nominal_z,measured_x,measured_y,"
                    "measured_z,run_order\nA,corner,1,1,0,2,1.1,0,2,1\n"
                    "A,corner,2,1,0,2,1.2,0,2,2\nA,corner,3,1,0,2,1.2,0,2,1\n")
    with pytest.raises(DatasetError, match=r"line 4, column run_order: run_order 1 appears "
                                           r"more than once \(also on line 2\)"):
        load_measurements(path)
