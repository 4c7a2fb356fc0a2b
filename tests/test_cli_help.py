"""`--help` describes every command and option; errors name the option given; replay and
compare never overwrite an earlier output silently; long commands say their stages and the
run's ETA starts at the first simulated step (issue 36)."""

from __future__ import annotations

import argparse
import time

import pytest

from uuv_casadi import cli
from uuv_casadi.progress import SimulatedTimeBar, Stages

PAPER = "configs/paper_docking.yaml"


def _commands(parser: argparse.ArgumentParser, name: str = "uuv-casadi"):
    """(name, parser) of every command and subcommand, walked from `parser`."""
    yield name, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub, child in action.choices.items():
                yield from _commands(child, f"{name} {sub}")


COMMANDS = dict(_commands(cli.build_parser()))


def test_the_walk_finds_every_command():
    assert {"uuv-casadi compare", "uuv-casadi codegen", "uuv-casadi bench"} <= set(COMMANDS)
    assert {"uuv-casadi model show", "uuv-casadi model import", "uuv-casadi run"} <= set(COMMANDS)


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_every_command_has_a_description_and_every_option_help(name):
    parser = COMMANDS[name]
    assert parser.description and len(parser.description) > 30, name
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction | argparse._SubParsersAction):
            continue
        assert action.help, f"{name} {action.option_strings or action.dest}: no help"


def test_the_top_level_help_has_no_rst_literals(capsys):
    with pytest.raises(SystemExit):
        cli.main(["--help"])
    out = capsys.readouterr().out
    assert "``" not in out and "COMMAND --help" in out


def test_an_unknown_name_in_controllers_is_reported_under_controllers(capsys):
    code = cli.main(["compare", PAPER, "--controllers", "pid,foo", "--out", "/nonexistent/x"])
    err = capsys.readouterr().err
    assert code == 2 and "--controllers: unknown controller 'foo'" in err


@pytest.mark.parametrize(
    ("marker", "what"), [("replay.csv", "replay"), ("comparison.json", "comparison")]
)
def test_an_earlier_output_is_refused_without_force_and_a_default_gets_a_new_name(
    tmp_path, capsys, marker, what
):
    earlier = tmp_path / "out"
    earlier.mkdir()
    (earlier / marker).write_text("earlier\n")
    with pytest.raises(cli.UserError, match=r"--out: .* holds an earlier .*--force"):
        cli.fresh_output(str(earlier), "unused", marker, False, what)
    assert cli.fresh_output(str(earlier), "unused", marker, True, what) == earlier
    default = tmp_path / "runs" / "log-replay"
    default.mkdir(parents=True)
    (default / marker).write_text("earlier\n")
    second = cli.fresh_output(None, str(default), marker, False, what)
    assert second == tmp_path / "runs" / "log-replay-2" and second.is_dir()
    (second / marker).write_text("second\n")
    assert cli.fresh_output(None, str(default), marker, False, what).name == "log-replay-3"
    assert (default / marker).read_text() == "earlier\n"  # never touched
    assert "holds an earlier" in capsys.readouterr().err


def test_replay_refuses_to_overwrite_an_earlier_replay(tmp_path, capsys):
    out = tmp_path / "replay"
    out.mkdir()
    (out / "replay.csv").write_text("t\n")
    log = tmp_path / "run.mcap"
    log.write_bytes(b"")
    assert cli.main(["replay", str(log), "--config", PAPER, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--force" in err


def test_stages_say_each_stage_and_how_long_the_last_took(capsys):
    stage = Stages("codegen")
    stage("building")
    stage("compiling")
    stage.done()
    lines = capsys.readouterr().err.splitlines()
    assert lines[0] == "codegen: building ..." and lines[2] == "codegen: compiling ..."
    assert lines[1].startswith("codegen:   took ") and lines[3].endswith(" s")
    Stages("bench", enabled=False)("silent")
    assert capsys.readouterr().err == ""


def test_the_run_eta_starts_at_the_first_step_not_at_the_build():
    bar = SimulatedTimeBar(1200.0, "qlpv_mpc")
    time.sleep(0.3)  # the build and compile before the first step
    before = time.time()
    bar.advance(0.5)
    bar.advance(10.0)
    assert bar.bar is not None and bar.bar.start_t >= before  # its clock: from the first step
    assert bar.bar.n == 10
    bar.close()


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_every_option_with_a_default_says_it(name):
    """An option whose default is a value (not unset, off or an empty list) names it."""
    for action in COMMANDS[name]._actions:
        default = action.default
        if not action.option_strings or default in (None, False, [], argparse.SUPPRESS):
            continue
        assert "default" in action.help, f"{name} {action.option_strings}: {action.help!r}"
