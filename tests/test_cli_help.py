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


def _tiny_variant(tmp_path, duration_s: float):
    from tests.conftest import scenario_variant, tiny_mpc

    def edit(data):
        tiny_mpc(data)
        data["simulation"]["duration_s"] = duration_s

    return str(scenario_variant(tmp_path, edit))


def _stage_lines(err: str, command: str) -> list[str]:
    return [line for line in err.splitlines() if line.startswith(f"{command}: ")]


@pytest.mark.slow
def test_codegen_says_each_stage_as_it_starts(tmp_path, capsys):
    """codegen's 60 s printed nothing until done (issue 36): a line per stage, the build of
    the phases, their export (the compile) and the measurement among them, each timed."""
    config = _tiny_variant(tmp_path, 5.0)
    assert cli.main(["codegen", config, "--out", str(tmp_path / "c"), "--no-measure"]) == 0
    lines = _stage_lines(capsys.readouterr().err, "codegen")
    said = [line for line in lines if line.endswith(" ...")]
    assert said[0] == "codegen: building each phase's QP ..."
    assert any(line.startswith("codegen: exporting 2 phases as C") for line in said)
    assert any(line.startswith("codegen: measuring memory") for line in said)
    assert sum("took" in line for line in lines) == len(said)


def test_bench_says_recording_and_timing(tmp_path, capsys):
    config = _tiny_variant(tmp_path, 5.0)
    assert cli.main(["bench", config, "--backend", "casadi", "--steps", "2"]) == 0
    said = _stage_lines(capsys.readouterr().err, "bench")
    assert "bench: recording the flight's inputs (cached by content) ..." in said
    assert {
        "bench: timing long/casadi on 2 steps ...",
        "bench: timing short/casadi on 2 steps ...",
    } <= set(said)


def test_replay_says_reading_replaying_and_drawing(tmp_path, capsys):
    pytest.importorskip("mcap_ros2", reason="needs the [mcap] extra")
    from tests.test_fieldlog import _nav, _write_log
    from uuv_casadi.fieldlog import messages as m

    log = tmp_path / "log.mcap"
    _write_log(log, [_nav(m.nanoseconds(0.25 * k), 0.01 * k) for k in range(8)])
    assert cli.main(["replay", str(log), "--config", PAPER, "--out", str(tmp_path / "r")]) == 0
    said = _stage_lines(capsys.readouterr().err, "replay")
    assert said[0] == f"replay: reading {log} ..."
    assert "replay: replaying 8 navigation messages, 0 fixes ..." in said
    assert "replay: drawing replay.png, writing replay.mcap ..." in said


@pytest.mark.slow
def test_compare_says_each_controllers_build_before_its_bar(tmp_path, capsys, monkeypatch):
    """compare's builds printed nothing (issue 36): each run says its build before its
    bar (the PID's is instant; the line is the same for a compiled MPC). Figures not
    drawn here (tests/test_figures.py checks them)."""
    for name in ("plot_run", "plot_comparison"):
        monkeypatch.setattr(f"uuv_casadi.reporting.{name}", lambda *args, **kwargs: None)
    config = _tiny_variant(tmp_path, 2.0)
    out = tmp_path / "cmp"
    cli.main(["compare", config, "--controllers", "pid", "--out", str(out)])
    err = capsys.readouterr().err
    assert "pid: building the controller ..." in err
    assert err.index("pid: building") < err.index("pid:  ")  # the bar: "pid:   0%| ..."
