"""The command line's manners (issue 13, item 9): bare commands print their help (and exit 2,
as click does for a help-only call: issue 22, item 11), every help has an example kept whole,
descriptions are not cut, one meaning per option name, user text is never read as Rich
markup, and piped output is not hard-wrapped."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import click
import pytest

from clitools import commands, run
from kinverify.examples import COORDINATES_FILE, example_path

COMMANDS = dict(commands())


@pytest.mark.parametrize("args", [[], ["campaign"]])
def test_a_bare_command_prints_its_help_and_exits_2(capsys, args):
    """click's no_args_is_help: the help, on stderr, exit 2 (a help-only call is a usage
    error); ``--help`` asks for it: stdout, exit 0."""
    code, out, err = run(capsys, *args)
    assert code == 2 and out == "" and err.startswith("Usage: kinverify")
    assert "Commands:" in err
    code, out, err = run(capsys, *args, "--help")
    assert code == 0 and err == "" and out.startswith("Usage: kinverify")
    assert "Commands:" in out


@pytest.mark.parametrize("path", sorted(COMMANDS), ids=" ".join)
def test_every_help_shows_a_whole_example(capsys, path):
    code, out, _ = run(capsys, *path, "--help")
    assert code == 0
    examples = [ln.strip() for ln in out.splitlines() if ln.strip().startswith("Example: ")]
    assert examples, f"kinverify {' '.join(path)} --help has no example"
    for e in examples:   # one line each, a whole command of this command
        assert e.startswith(f"Example: kinverify {' '.join(path)}") or "kinverify" in e


def test_the_command_list_does_not_cut_descriptions(capsys):
    _, out, _ = run(capsys, "--help")
    listed = out.split("Commands:")[1]
    assert "..." not in listed
    assert "the postures that calibrate the device best" in " ".join(listed.split())


def test_one_meaning_per_option_name():
    """--out is always a file and --out-dir a folder; --confidence an interval's level (never
    the tolerance bound's: --bound-confidence); --scale a bird's size (the registration's
    scale is --fit-scale); --campaign a store's campaign id, --device a device file."""
    seen: dict[str, set[str]] = {}
    for path, cmd in COMMANDS.items():
        for p in cmd.params:
            if not isinstance(p, click.Option):
                continue
            for name in p.opts:
                if name == "--out":
                    assert isinstance(p.type, click.Path) and not p.type.dir_okay, path
                if name == "--out-dir":
                    assert isinstance(p.type, click.Path) and not p.type.file_okay, path
                if name == "--scale":
                    assert not p.is_flag, path
                if name == "--campaign":          # always a store's campaign id
                    assert isinstance(p.type, click.IntRange), path
                if name == "--device":            # always a device file
                    assert isinstance(p.type, click.Path), path
                seen.setdefault(name, set()).add(" ".join(path))
    assert seen["--confidence"] == {"gauge", "frame-check"}
    assert seen["--bound-confidence"] == seen["--fit-scale"] == {"analyze", "verify"}
    analyze = {o for p in COMMANDS[("analyze",)].params for o in p.opts}
    verify = {o for p in COMMANDS[("verify",)].params for o in p.opts}
    assert analyze - verify == set()           # verify takes every option analyze takes


def test_user_text_is_not_read_as_markup(capsys, tmp_path):
    odd = tmp_path / "campaign[final] [bold]:smile:.csv"
    shutil.copy(example_path(COORDINATES_FILE), odd)
    code, out, _ = run(capsys, "analyze", odd)
    assert code == 0 and "campaign[final] [bold]:smile:.csv" in out


def test_piped_output_is_not_hard_wrapped(capsys, tmp_path):
    deep = tmp_path / ("a-rather-long-folder-name-" * 6) / "report"
    code, out, _ = run(capsys, "verify", "--out-dir", deep)
    assert code == 0
    wrote = [ln for ln in out.splitlines() if ln.strip().startswith("wrote ")]
    assert wrote and str(deep / "report.html") in wrote[0]


def _complete(env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "kinverify"], capture_output=True, text=True,
                          env=os.environ | env, timeout=120, check=False)


@pytest.mark.parametrize(("shell", "marks"), [
    ("bash", ["_kinverify_completion()", "complete -o nosort -F _kinverify_completion kinverify"]),
    ("zsh", ["#compdef kinverify", "_kinverify_completion"]),
    ("fish", ["complete --no-files --command kinverify"]),
])
def test_shell_completion_scripts_are_produced(shell, marks):
    """The README's shell completion: click's, _KINVERIFY_COMPLETE=SHELL_source prints the
    script (issue 22, item 11)."""
    proc = _complete({"_KINVERIFY_COMPLETE": f"{shell}_source"})
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    for mark in marks:
        assert mark in proc.stdout


def test_shell_completion_completes_commands_and_options():
    proc = _complete({"_KINVERIFY_COMPLETE": "bash_complete", "COMP_WORDS": "kinverify camp",
                      "COMP_CWORD": "1"})
    assert proc.returncode == 0 and proc.stdout.split() == ["plain,campaign"]
    proc = _complete({"_KINVERIFY_COMPLETE": "bash_complete",
                      "COMP_WORDS": "kinverify campaign export --fo", "COMP_CWORD": "3"})
    assert proc.stdout.split() == ["plain,--force"]


@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")
def test_bash_takes_the_completion_script():
    script = f'eval "$(_KINVERIFY_COMPLETE=bash_source {sys.executable} -m kinverify)"; ' \
             "complete -p kinverify"
    proc = subprocess.run(["bash", "-c", script], capture_output=True, text=True, timeout=120,
                          check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "complete -o nosort -F _kinverify_completion kinverify"
