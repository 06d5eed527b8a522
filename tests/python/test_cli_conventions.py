"""The command line follows the ecosystem's conventions: `python -m flexspace`, a bundled name
or a path wherever a scenario is accepted, help text with defaults for every argument,
`--quiet` on every long command, messages on stderr through logging, results on stdout, and no
carriage-return animation when stderr is not a terminal."""

import argparse
import subprocess
import sys

import pytest
from flexspace import bundled_names, bundled_scenario, load_scenario
from flexspace.cli import build_parser, main
from flexspace.config import ConfigError

SHORT = ["--out"]


def _subparsers(parser):
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices


def test_every_argument_of_every_subcommand_has_help_and_shows_its_default():
    parser = build_parser()
    for name, sub in _subparsers(parser).items():
        assert isinstance(sub.formatter_class, type) and issubclass(
            sub.formatter_class, argparse.ArgumentDefaultsHelpFormatter
        ), name
        text = sub.format_help()
        for action in sub._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            assert action.help, f"{name} {action.dest} has no help"
            if action.option_strings and action.default not in (None, False, argparse.SUPPRESS) and not action.required:
                assert f"(default: {action.default})" in " ".join(text.split()), f"{name} {action.dest}"


def test_long_commands_take_quiet():
    subs = _subparsers(build_parser())
    for name in ("run", "paper", "sweep", "animate"):
        assert "--quiet" in subs[name].format_help(), name


def test_python_dash_m_flexspace_runs_the_cli():
    out = subprocess.run([sys.executable, "-m", "flexspace", "--version"], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.startswith("flexspace ")
    help_text = subprocess.run([sys.executable, "-m", "flexspace", "run", "--help"], capture_output=True, text=True)
    assert "bundled:NAME" in help_text.stdout and "paper" in help_text.stdout


def test_bundled_names_paths_and_errors():
    assert {"paper", "paper_as_printed"} <= set(bundled_names())
    for ref in ("paper", "bundled:paper", bundled_scenario("paper"), str(bundled_scenario("paper"))):
        assert load_scenario(ref).name == "paper"
    with pytest.raises(ConfigError, match="no bundled scenario 'nope'; bundled: .*paper"):
        bundled_scenario("nope")
    with pytest.raises(ConfigError, match="bundled: .*paper_as_printed"):
        load_scenario("bundled:nope")
    with pytest.raises(ConfigError, match="not found"):
        load_scenario("no/such/file.toml")


def test_run_accepts_a_bundled_name_and_quiet_keeps_stderr_empty(tmp_path, capsys, monkeypatch):
    from flexspace import cli

    monkeypatch.setattr(cli, "load_scenario", lambda ref: load_scenario(ref).replace("simulation", duration=0.3))
    assert main(["run", "paper", "--out", str(tmp_path / "a"), "--quiet"]) == 0
    out, err = capsys.readouterr()
    assert "status ok" in out and err == ""
    assert main(["run", "bundled:paper", "--out", str(tmp_path / "b")]) == 0
    out, err = capsys.readouterr()
    assert "status ok" in out and "wrote" not in out and "wrote" in err


def test_paper_progress_without_a_terminal_is_one_line_per_run(tmp_path):
    # stderr is a pipe here, as in CI logs: no carriage returns, one log line per closed-loop run.
    script = (
        "import sys; from flexspace import cli, paper;"
        "paper.reproduce = lambda out, a, b, quick, step, **kw: [step(f'run {i}') for i in range(3)] and sys.exit(0);"
        "cli.main(['paper', '--out', sys.argv[1], '--quick'])"
    )
    res = subprocess.run([sys.executable, "-c", script, str(tmp_path)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert "\r" not in res.stderr
    assert [line for line in res.stderr.splitlines() if "flexspace paper: " in line] == [
        f"flexspace: INFO: flexspace paper: {i + 1}/8 run {i}" for i in range(3)
    ]
    quiet = subprocess.run(
        [sys.executable, "-c", script.replace("'--quick'", "'--quick', '-q'"), str(tmp_path)],
        capture_output=True,
        text=True,
    )
    assert quiet.returncode == 0 and quiet.stderr == ""


def test_bundled_names_are_scenarios_only():
    names = bundled_names()
    assert "monte_carlo_link_mass_stiffness" not in names  # a sweep file, not a scenario
    for name in names:
        load_scenario(name)
