"""Progress on long work (issue 22, item 7): every long library job tells a plain callable
how far it has got (counts that never go back, the last one at the total), and the command
line draws a Rich bar from it on a terminal's stderr only: never into a pipe, never under
--json, never for a job that ends within PROGRESS_DELAY."""

from __future__ import annotations

import json
import os
import pty
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import kinverify as kv
from clitools import run
from kinverify.calibration import calibrate
from kinverify.calibration.design import design_calibration
from kinverify.calibration.validation import planned_folds
from kinverify.campaign.files import load_measurements
from kinverify.cli import _common
from kinverify.examples import COORDINATES_FILE, example_path
from kinverify.progress import Tally, part
from kinverify.reach_map import reach_map
from kinverify.streaming import exact_quantiles, fold_blocks, run_blocks
from kinverify.uncertainty import device_budget, monte_carlo
from kinverify.uncertainty.streamed import monte_carlo_streamed

REPO = Path(__file__).resolve().parents[1]


class Told:
    """A progress callable that keeps what it is told."""

    def __init__(self) -> None:
        self.calls: list[tuple[int, int | None]] = []

    def __call__(self, done: int, total: int | None) -> None:
        self.calls.append((done, total))

    def check(self, total: int | None = None) -> list[int]:
        """The contract: counts that never go back, a total never below its count, the last
        call at its total (``total`` when given); the counts."""
        assert self.calls, "never told"
        done = [d for d, _ in self.calls]
        assert done == sorted(done) and done[0] >= 0
        assert all(t is None or t >= d for d, t in self.calls)
        last = self.calls[-1]
        assert last[0] == last[1]
        if total is not None:
            assert last[1] == total
        return done


def test_a_tally_counts_toward_its_total():
    told = Told()
    t = Tally(told, 3)
    t.add()
    t.add(2)
    t.add()                       # one more than expected: the total follows the count
    t.expect(10)
    t.add()
    t.finish()
    assert told.calls == [(1, 3), (3, 3), (4, 4), (5, 10), (5, 5)]
    silent = Tally(None, 5)
    silent.add()
    silent.finish()               # nobody to tell: nothing fails
    assert part(None, 0, 1, 1) is None


def test_parts_count_toward_one_total():
    told = Told()
    second = part(told, 100, 30, 300, cap=100)     # blocks of 30 trials, 100 trials a pass
    assert second is not None
    for b in range(1, 5):
        second(b, 4)
    assert told.calls == [(130, 300), (160, 300), (190, 300), (200, 300)]


def test_blocks_tell_each_block_in_order():
    told = Told()
    run_blocks(lambda b: np.array([float(b)]), 7, 1, workers=2, progress=told)
    assert told.calls == [(b, 7) for b in range(1, 8)]
    told = Told()
    fold_blocks(lambda b: np.array([float(b), -b]), 5, 2, 1, progress=told)
    assert told.calls == [(b, 5) for b in range(1, 6)]


@pytest.mark.parametrize("known", [False, True])
def test_exact_quantiles_tell_their_passes(known):
    blocks = [np.random.default_rng(b).standard_normal((100, 2)) for b in range(4)]
    whole = np.concatenate(blocks)
    told = Told()
    extremes = (whole.min(axis=0), whole.max(axis=0)) if known else None
    exact_quantiles(lambda b: blocks[b], 4, [0.5], extremes=extremes, progress=told)
    passes = 2 if known else 3
    assert told.check(4 * passes) == list(range(1, 4 * passes + 1))


@pytest.fixture(scope="module")
def cutter():
    mech = kv.load_mechanism(None)
    return mech, device_budget(mech), mech.checked_inverse(np.array([24.987, 25.354]), "home")


def test_a_fixed_monte_carlo_tells_its_trials(cutter):
    mech, budget, q = cutter
    told = Told()
    r = monte_carlo(mech, budget, q, trials=120_000, batch_size=20_000, progress=told)
    done = told.check(120_000)
    assert all(t == 120_000 for _, t in told.calls)
    assert done[:-1] == list(range(20_000, 120_001, 20_000))      # each chunk of 20,000
    quiet = monte_carlo(mech, budget, q, trials=120_000, batch_size=20_000)
    np.testing.assert_array_equal(r.interval, quiet.interval)     # it changes nothing


def test_an_adaptive_monte_carlo_knows_its_total_at_the_end(cutter):
    mech, budget, q = cutter
    told = Told()
    r = monte_carlo(mech, budget, q, ndig=1, progress=told)
    assert told.check(r.trials) == [10_000 * k for k in range(1, r.trials // 10_000 + 1)] \
        + [r.trials]
    assert all(t is None for _, t in told.calls[:-1])


def test_a_streamed_monte_carlo_tells_its_three_passes(cutter):
    mech, budget, q = cutter
    told = Told()
    r = monte_carlo_streamed(mech, budget, q, trials=100_000, block_trials=30_000,
                             workers=1, progress=told)
    # blocks of 30,000, 30,000, 30,000 and 10,000 trials, three times over
    per_pass = [30_000, 60_000, 90_000, 100_000]
    assert told.check(300_000) == per_pass + [100_000 + d for d in per_pass] + \
        [200_000 + d for d in per_pass]
    assert r.trials == 100_000


def test_a_reach_map_tells_its_samples():
    told = Told()
    reach_map(kv.load_mechanism(None), samples=25_000, bins=10, block=10_000, progress=told)
    assert told.calls == [(10_000, 25_000), (20_000, 25_000), (25_000, 25_000)]


@pytest.mark.parametrize(("points", "folds", "expected"), [
    (1, 5, 0),          # nothing to hold out
    (5, 5, 5),          # leave one point out; 5-fold of 5 points is that again
    (5, 10, 5),
    (30, 5, 35),        # 30 points left out one at a time, then 5 folds
    (30, 0, 30),
    (100, 5, 5),        # beyond LOPO_LIMIT (60): the k-fold only
    (100, 1, 0),
])
def test_planned_folds(points, folds, expected):
    assert planned_folds(points, folds) == expected


def test_a_calibration_tells_its_fits():
    mech = kv.load_mechanism(REPO / "examples" / "five_bar.toml")
    m = load_measurements(REPO / "examples" / "five_bar_calibration.csv", inputs=mech.inputs)
    told = Told()
    cal = calibrate(mech, m, instrument_sigma=0.02, folds=4, progress=told)
    planned = 1 + planned_folds(len(m.points), 4)
    done = told.check()
    assert told.calls[0] == (1, planned) and done[-1] == planned
    assert done == [*range(1, planned + 1), planned]
    assert cal.validation is not None


def test_an_optimal_design_tells_its_scans():
    told = Told()
    n = 12
    d = design_calibration(kv.load_mechanism(None), n, candidates=300, progress=told)
    done = told.check()
    assert done[:-1] == list(range(1, len(done))) and done[-1] == done[-2]  # a scan at a time
    # n for the holds' plan (once per hold it decides), n for the final one, n per exchange
    assert done[-1] % n == 0 and 3 * n <= done[-1] <= 5 * n + n * len(d.held)
    assert told.calls[0] == (1, 5 * n)


def test_a_servo_simulation_tells_its_samples(tmp_path):
    from kinverify.joint_cutter.device_file import load_device
    from kinverify.motion.servo import PROGRESS_EVERY, simulate_servo

    dev = load_device(None)
    n = 2 * PROGRESS_EVERY + 500
    t = np.arange(n) / dev.servo[0].rate
    counts = np.tile([8620, -8625], (n, 1))
    told = Told()
    simulate_servo(dev, t, counts, hold=0.0, progress=told)
    assert told.calls == [(PROGRESS_EVERY, n), (2 * PROGRESS_EVERY, n), (n, n)]


def test_a_report_names_its_steps(tmp_path):
    from kinverify.report import build_report
    from kinverify.report.build import report_steps

    m = load_measurements(example_path(COORDINATES_FILE))
    steps: list[str] = []
    build_report(m, kv.load_mechanism(None), tmp_path / "r", data_label="d", gauge_label=None,
                 device_label="x", observations_csv=True, progress=steps.append)
    assert tuple(steps) == report_steps(observations_csv=True)
    assert report_steps(pdf=True)[-1] == "printing to PDF"


# the command line's bar


def test_the_count_of_a_bar_over_passes():
    bar = _common.ProgressBar("x", "trials", passes=3, show=False)
    assert bar._count(0, None) == "0 trials"
    assert bar._count(150, 300) == "50/100 trials, pass 2 of 3"
    assert bar._count(300, 300) == "100/100 trials, pass 3 of 3"
    bar.close()
    one = _common.ProgressBar("x", "fits", show=False)
    assert one._count(1_234, 5_000) == "1,234/5,000 fits"
    one.close()


def test_no_bar_into_a_pipe_and_none_under_json(capsys, monkeypatch):
    """stderr is no terminal here (pytest captures it): nothing on it, however long the job;
    under --json stdout is the one document."""
    monkeypatch.setattr(_common, "PROGRESS_DELAY", 0.0)
    code, out, err = run(capsys, "uncertainty", "--monte-carlo", "--trials", "30000")
    assert (code, err) == (0, "") and "Monte Carlo: 30,000 trials" in out
    code, out, err = run(capsys, "uncertainty", "--monte-carlo", "--trials", "30000", "--json")
    assert (code, err) == (0, "")
    assert json.loads(out)["monte_carlo"]["trials"] == 30_000


def _on_a_terminal(*args: str, delay: float) -> tuple[int, str, str]:
    """Run ``kinverify ARGS`` with stderr on a pseudo-terminal (stdout a pipe) and the bar's
    delay set; (exit code, stdout, what the terminal got)."""
    master, slave = pty.openpty()
    code = (f"import sys\nimport kinverify.cli._common as c\nc.PROGRESS_DELAY = {delay!r}\n"
            "from kinverify.cli import main\nsys.exit(main(sys.argv[1:]))")
    env = os.environ | {"TERM": "xterm-256color", "COLUMNS": "160"}
    env.pop("NO_COLOR", None)
    proc = subprocess.Popen([sys.executable, "-c", code, *args], stdout=subprocess.PIPE,
                            stderr=slave, stdin=subprocess.DEVNULL, env=env)
    os.close(slave)
    chunks = []
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:          # the child has closed the terminal
            break
        if not chunk:
            break
        chunks.append(chunk)
    os.close(master)
    assert proc.stdout is not None
    out = proc.stdout.read().decode("utf-8")
    proc.stdout.close()
    return proc.wait(timeout=600), out, b"".join(chunks).decode("utf-8", "replace")


def test_a_bar_on_a_terminal():
    """A terminal's stderr gets the bar (description, count, percentage, ETA) and stdout the
    same text as without one; under --json the terminal gets nothing; a job that ends before
    the delay shows no bar."""
    code, out, tty = _on_a_terminal("uncertainty", "--monte-carlo", "--trials", "100000",
                                    delay=0.0)
    assert code == 0
    assert "Monte Carlo" in tty and "100,000/100,000 trials" in tty and "100%" in tty
    assert "ETA" in tty
    assert "\x1b" not in out and "Monte Carlo: 100,000 trials" in out
    code, out, tty = _on_a_terminal("uncertainty", "--monte-carlo", "--trials", "100000",
                                    "--json", delay=0.0)
    assert code == 0 and tty == "" and json.loads(out)["monte_carlo"]["trials"] == 100_000
    code, out, tty = _on_a_terminal("uncertainty", "--monte-carlo", "--trials", "100000",
                                    delay=1e6)
    assert code == 0 and tty == "" and "Monte Carlo: 100,000 trials" in out
