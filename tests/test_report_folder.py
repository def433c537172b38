"""A report folder is all one run or untouched: swapped in whole, never mixed with an older
run, refused when another run writes it, and a kill at any moment leaves one complete report
and no temporary files (issue 13, item 7)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from clitools import run, signals_as_at_a_terminal
from kinverify.errors import ReportBusyError, WriteError
from kinverify.report import folder
from kinverify.report.folder import report_folder


def _write(work: Path, names: list[str], tag: str) -> None:
    (work / "figures").mkdir()
    for n in names:
        (work / "figures" / f"{n}.png").write_text(tag)
    (work / "results.json").write_text(json.dumps({"run": tag, "figures": names}))
    (work / "report.html").write_text(tag)


def test_a_new_run_replaces_the_old_one_whole(tmp_path):
    out = tmp_path / "report"
    with report_folder(out) as work:
        _write(work, ["a", "b"], "one")
    with report_folder(out) as work:
        assert not (work / "figures").exists()          # a fresh folder, not the old one
        _write(work, ["a"], "two")
    assert sorted(p.name for p in (out / "figures").iterdir()) == ["a.png"]   # b is not left
    assert (out / "figures" / "a.png").read_text() == "two"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]   # nothing beside it


def test_a_failed_run_leaves_the_old_report_untouched(tmp_path):
    out = tmp_path / "report"
    with report_folder(out) as work:
        _write(work, ["a"], "one")
    with pytest.raises(KeyboardInterrupt), report_folder(out) as work:
        _write(work, ["z"], "two")
        raise KeyboardInterrupt
    assert json.loads((out / "results.json").read_text())["run"] == "one"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


def test_the_two_rename_fallback_gives_the_same_result(tmp_path, monkeypatch):
    monkeypatch.setattr(folder, "_exchange", lambda a, b: False)
    out = tmp_path / "report"
    for tag in ("one", "two"):
        with report_folder(out) as work:
            _write(work, [tag], tag)
    assert sorted(p.name for p in (out / "figures").iterdir()) == ["two.png"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


def test_a_run_killed_between_the_two_renames_is_repaired(tmp_path):
    out = tmp_path / "report"
    with report_folder(out) as work:
        _write(work, ["a"], "one")
    # the half-way state of the fallback: the old report put aside, the new one unfinished
    os.replace(out, tmp_path / ".report.kinverify-old-x1")
    (tmp_path / ".report.kinverify-new-x2").mkdir()
    with pytest.raises(RuntimeError), report_folder(out):
        raise RuntimeError("stop")
    assert json.loads((out / "results.json").read_text())["run"] == "one"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


def test_a_second_run_into_the_same_folder_is_refused(tmp_path, capsys):
    out = tmp_path / "report"
    with report_folder(out) as work:
        _write(work, ["a"], "one")
        busy = pytest.raises(ReportBusyError, match="another kinverify run is writing")
        with busy, report_folder(out):
            pass
        code, _, err = run(capsys, "verify", "--out-dir", out)
        assert code == 2 and err.count("\n") == 1 and "another kinverify run" in err
    assert json.loads((out / "results.json").read_text())["run"] == "one"


@pytest.mark.parametrize("content", [["notes.txt"], ["figures/notes.txt"], ["data.csv"]])
def test_a_folder_of_other_files_is_never_replaced(tmp_path, content):
    out = tmp_path / "mine"
    for name in content:
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        (out / name).write_text("keep me")
    with pytest.raises(WriteError, match="no kinverify report has"), report_folder(out):
        pytest.fail("must not start")
    assert all((out / name).read_text() == "keep me" for name in content)


def test_a_file_or_a_link_as_the_folder_is_refused(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(WriteError, match="it is a file"), report_folder(tmp_path / "f"):
        pass
    (tmp_path / "target").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "target")
    with pytest.raises(WriteError, match="symbolic link"), report_folder(tmp_path / "link"):
        pass
    under_a_file = report_folder(tmp_path / "f" / "report")
    with pytest.raises(WriteError, match="is a file, not a folder"), under_a_file:
        pass


def _complete(out: Path) -> str:
    """The run a complete report folder comes from; fails on a mixed or partial one."""
    doc = json.loads((out / "results.json").read_text())
    figures = {p.stem for p in (out / "figures").glob("*.png")}
    assert figures == set(doc["figures"])
    assert {p.stem for p in (out / "figures").glob("*.svg")} == figures
    assert (out / "report.html").read_text().rstrip().endswith("</html>")
    assert not [p for p in out.rglob("*") if p.name.startswith(".")]   # no temp file inside
    return str(doc["inputs"]["data"])


def _no_process_outlives_it(out: Path) -> None:
    """Wait (a state, not a delay: up to a minute on a busy machine) until no process of a
    killed verify into ``out`` is left: its figure-encoding child dies with it (Linux)."""
    proc = Path("/proc")
    if not proc.is_dir():
        return
    needle = str(out).encode()

    def alive() -> list[str]:
        found = []
        for entry in proc.iterdir():
            if entry.name.isdigit():
                try:
                    cmdline = (entry / "cmdline").read_bytes()
                    state = (entry / "stat").read_text().split(") ")[-1][:1]
                except OSError:
                    continue
                if needle in cmdline and state != "Z":
                    found.append(entry.name)
        return found

    deadline = time.monotonic() + 60
    while alive():
        assert time.monotonic() < deadline, f"processes outlive the killed verify: {alive()}"
        time.sleep(0.05)


def test_sigkill_at_any_moment_leaves_one_complete_report(tmp_path):
    """verify into a folder holding a report of another campaign, killed at random moments:
    the folder is always that old report or the complete new one."""
    out = tmp_path / "report"
    cmd = [sys.executable, "-m", "kinverify", "verify", "--out-dir", str(out)]
    subprocess.run(cmd, check=True, capture_output=True)
    first = _complete(out)
    rng = np.random.default_rng(13)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    full = time.perf_counter() - t0
    (out / "results.json").write_text(
        json.dumps(json.loads((out / "results.json").read_text()) | {"inputs": {"data": "old"}}))
    seen = set()
    for delay in rng.uniform(0.3 * full, 1.05 * full, 6):
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        _no_process_outlives_it(out)
        seen.add(_complete(out))
        if _complete(out) != "old":   # a new report landed: make the next one replace an old
            (out / "results.json").write_text(json.dumps(
                json.loads((out / "results.json").read_text()) | {"inputs": {"data": "old"}}))
    assert seen <= {"old", first}
    run_beside = sorted(p.name for p in tmp_path.iterdir())
    assert run_beside[-1] == "report"   # only dead runs' folders beside it, never inside
    subprocess.run(cmd, check=True, capture_output=True)   # the next run clears them
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


def _children(pid: int) -> list[int]:
    kids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().split(") ")[-1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                kids.append(int(entry.name))
    return kids


def _cpu_ticks(pid: int) -> int:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().split(") ")[-1].split()
    except OSError:
        return 1 << 30   # gone: as good as done
    return int(fields[11]) + int(fields[12])


@pytest.mark.skipif(not Path("/proc").is_dir() or sys.platform != "linux",
                    reason="reads /proc to find the figure encoder (Linux)")
@pytest.mark.parametrize("how", ["SIGINT to the group", "SIGHUP"])
def test_a_signal_while_figures_are_encoded_leaves_one_line_and_no_process(tmp_path, how):
    """Ctrl-C (SIGINT to the whole process group) or SIGHUP while the forked encoder works:
    the parent says one line, the child prints nothing and dies with it. The moment is the
    encoder's own progress (its first 0.2 s of CPU), never the clock."""
    out = tmp_path / "report"
    proc = subprocess.Popen([sys.executable, "-m", "kinverify", "verify", "--out-dir", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=signals_as_at_a_terminal)
    deadline = time.monotonic() + 120
    kids: list[int] = []
    while proc.poll() is None and not kids:
        kids = _children(proc.pid)
        assert time.monotonic() < deadline
        time.sleep(0.01)
    while proc.poll() is None and kids and _cpu_ticks(kids[0]) < 20:
        assert time.monotonic() < deadline
        time.sleep(0.01)
    if how == "SIGHUP":
        proc.send_signal(signal.SIGHUP)
    else:
        os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert "Traceback" not in err and len(err.strip().splitlines()) <= 1, err
    assert proc.returncode != 0, "the signal did not stop the run"
    _no_process_outlives_it(out)
