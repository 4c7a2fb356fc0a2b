"""`uuv-casadi check` accepts a file only if every command it is written for accepts it.

A property over the shipped configs and mutations of them (issue 32: `check` passed a PID
`max_force` of 5 entries for a 6-DOF vehicle that `run --controller pid` refused, and
refused every step-test file): for each file `check` accepts, each command's own loading
path (not a full run) accepts it too — `run`, `compare`, `suite` and `bench` a docking
scenario, `montecarlo` one with a ``campaign:`` section, `steptest` one with a
``step_test:`` section; a file `check` refuses, `run` refuses with the same line. And an
output that cannot be written is exit 2 naming the path, before anything runs.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import yaml

from uuv_casadi import cli
from uuv_casadi.campaign.suite import suite_files
from uuv_casadi.campaign.trials import trial_parameters, trial_scenario
from uuv_casadi.controller.interface import ControllerKind
from uuv_casadi.errors import ConfigError
from uuv_casadi.formulation.phase import QpSolver
from uuv_casadi.scenario import load_scenario, with_qp_solver
from uuv_casadi.scenario.layers import scenario_mapping
from uuv_casadi.simulation.registry import build_controller
from uuv_casadi.simulation.step_response import load_step_test

from .conftest import ROOT

SHIPPED = sorted((ROOT / "configs").glob("*.yaml")) + sorted(
    [
        *(ROOT / "configs" / "scenarios").glob("*.yaml"),
        *(ROOT / "configs" / "robustness").glob("*.yaml"),
    ]
)
BLUEROV2 = ROOT / "configs" / "bluerov2_docking.yaml"  # a 6-DOF commanded vehicle
PAPER = ROOT / "configs" / "paper_docking.yaml"  # a 5-DOF one (roll held at zero)


def _layer(tmp_path: Path, base: Path, name: str, text: str) -> Path:
    """A file over `base` (absolute) stating `text`'s keys."""
    path = tmp_path / f"{name}.yaml"
    path.write_text(f"base: {base}\n{text}")
    return path


MUTATIONS = {  # name: (base, the keys stated over it)
    "pid_5_limits_on_6_dofs": (BLUEROV2, "controllers: {pid: {max_force: [9, 9, 9, 9, 9]}}\n"),
    "pid_6_limits_on_6_dofs": (BLUEROV2, "controllers: {pid: {max_force: [9, 9, 9, 9, 9, 9]}}\n"),
    "pid_6_limits_on_5_dofs": (PAPER, "controllers: {pid: {max_force: [9, 9, 9, 9, 9, 9]}}\n"),
    "pid_vehicle_limits": (PAPER, "controllers: {pid: {max_force: vehicle}}\n"),
    "pid_stated_roll_gain": (PAPER, "controllers: {pid: {phi: {p: 1, i: 0, d: 1}}}\n"),
    "step_pid_5_limits": (
        ROOT / "configs" / "bluerov2_step_test.yaml",
        "step_test: {start_m: [0, 0, 2], step_m: [0.6, 0.6, 0.3], horizon: 40,"
        " pid: {dt: 0.1, max_force: [9, 9, 9, 9, 9]}}\n",
    ),
    "step_over_docking": (
        PAPER,
        "step_test: {start_m: [0, 0, 9], step_m: [1, 1, 0.5], duration_s: 30, horizon: 20}\n",
    ),
    "current_25_kn": (PAPER, "simulation: {current: {direction_deg: 45, speed_kn: 25}}\n"),
    "station_3_km": (
        PAPER,
        "simulation: {mothership_motion: {kind: prescribed, prescribed: {x: '3000'}}}\n",
    ),
    "campaign_over_bluerov2": (
        BLUEROV2,
        "campaign: {seed: 1, trials: 4, uuv_start_offset: {x_m: [-0.5, 0.5]}}\n",
    ),
    "campaign_speed_without_direction": (PAPER, "campaign: {current: {speed_kn: [0.1, 0.5]}}\n"),
    "roll_limit_unpredicted": (
        PAPER,
        "mpc: {phases: {long: {constraints: {roll_max_deg: 5}}}}\n",
    ),
    "lag_unresolved": (
        ROOT / "configs" / "bluerov2_six_thrusters.yaml",
        "simulation: {plant_step_s: 0.1, sensor_tick_s: 0.1}\nmpc: {phases: {long: {dt: 0.3}}}\n",
    ),
}
#: The mutations `check` refuses (each a trip a command would otherwise meet later).
REFUSED = {
    "pid_5_limits_on_6_dofs", "pid_6_limits_on_5_dofs", "step_pid_5_limits", "current_25_kn",
    "station_3_km", "campaign_speed_without_direction", "roll_limit_unpredicted",
    "lag_unresolved",
}  # fmt: skip


def _files(tmp_path: Path) -> list[Path]:
    mutated = [_layer(tmp_path, base, name, text) for name, (base, text) in MUTATIONS.items()]
    return [*SHIPPED, *mutated]


def _check(path: Path, capsys) -> tuple[int, str]:
    code = cli.main(["check", str(path)])
    return code, capsys.readouterr().err


def _every_loader_accepts(path: Path) -> None:
    """Each command's loading path, as the command runs it before anything flies."""
    if "step_test" in scenario_mapping(path):
        load_step_test(path)  # steptest
        return
    scenario = load_scenario(path)  # run, compare, suite, bench
    for kind in (ControllerKind.PID,):  # the in-process controller built from settings alone
        build_controller(scenario, kind).close()
    assert suite_files([path]) == [path]
    with_qp_solver(scenario, QpSolver.QRQP)  # bench --qp-solver
    campaign = scenario.settings.campaign
    if campaign is not None:  # montecarlo: its trials' scenarios
        units = [unit.name for unit in scenario.vehicle.thrusters.units]  # as the runner
        for index in range(min(campaign.total_trials or 4, 4)):
            trial_scenario(scenario, trial_parameters(campaign, index, units))


def test_every_file_check_accepts_is_accepted_by_each_command(tmp_path, capsys):
    accepted = []
    for path in _files(tmp_path):
        code, err = _check(path, capsys)
        if code == 0:
            _every_loader_accepts(path)
            accepted.append(path.stem)
        else:  # refused: by the command's own loader too, with the same line
            assert code == 2 and err.count("\n") == 1, err
            loader = load_step_test if "step_test" in scenario_mapping(path) else load_scenario
            with pytest.raises(ConfigError) as info:
                loader(path)
            assert err == f"uuv-casadi: error: {info.value}\n"
    shipped = {p.stem for p in SHIPPED}
    assert shipped <= set(accepted)  # every shipped config, the step tests included
    assert set(MUTATIONS) - set(accepted) == REFUSED


@pytest.mark.parametrize("name", ["pid_5_limits_on_6_dofs", "pid_6_limits_on_5_dofs"])
def test_check_and_run_refuse_a_pid_limit_list_of_the_wrong_length_alike(tmp_path, capsys, name):
    """Issue 32: `check` passed what `run --controller pid` refused; now both refuse it at
    load, naming the key and the expected length."""
    path = _layer(tmp_path, *MUTATIONS[name][:1], name, MUTATIONS[name][1])
    code, checked = _check(path, capsys)
    assert code == 2
    assert cli.main(["run", str(path), "--controller", "pid", "--out", str(tmp_path / "r")]) == 2
    ran = capsys.readouterr().err
    assert checked == ran and f"{path}: controllers.pid.max_force: expected " in ran
    expected = "6 limits" if "6_dofs" in name else "5 limits"
    assert expected in ran and "one per commanded DOF" in ran
    assert not (tmp_path / "r").exists()  # refused before anything ran


@pytest.mark.parametrize("name", ["bluerov2_step_test.yaml", "step_test.yaml"])
def test_check_accepts_the_shipped_step_tests(capsys, name):
    """Issue 32: `check configs/bluerov2_step_test.yaml` said `step_test: unknown key`."""
    code = cli.main(["check", str(ROOT / "configs" / name)])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "valid step test" in out and "\nstep_test:\n" in out and "    max_force: " in out


def test_a_step_test_needs_no_mother_ship(tmp_path, capsys):
    """Issue 32: `steptest` demanded a mother ship it does not use."""
    data = yaml.safe_load((ROOT / "configs" / "bluerov2_docking.yaml").read_text())
    mpc = {"model": "improved", "phases": data["mpc"]["phases"]}
    step = {"start_m": [0, 0, 2], "step_m": [0.6, 0.6, 0.3], "horizon": 40, "duration_s": 60}
    path = tmp_path / "own_step.yaml"
    vehicle = ROOT / "models" / "bluerov2_heavy.yaml"
    path.write_text(yaml.safe_dump({"vehicle": str(vehicle), "mpc": mpc, "step_test": step}))
    assert load_step_test(path).vehicle.name == "bluerov2_heavy"
    assert cli.main(["check", str(path)]) == 0, capsys.readouterr().err


def _unwritable_argv(command: str, out: str) -> list[str]:
    paper, scenario = str(PAPER), str(ROOT / "configs" / "scenarios" / "abeam.yaml")
    return {
        "run": ["run", paper, "--out", out],
        "compare": ["compare", paper, "--out", out],
        "montecarlo": ["montecarlo", str(ROOT / "configs" / "montecarlo_table3.yaml"),
                       "--trials", "1", "--out", out],
        "suite": ["suite", scenario, "--seeds", "0", "--out", out],
        "steptest": ["steptest", "--out", out],
        "bench": ["bench", "--steps", "1", "--json", f"{out}/bench.json"],
        "export": ["codegen", paper, "--out", out],
    }[command]  # fmt: skip


COMMANDS = ["run", "compare", "montecarlo", "suite", "steptest", "bench", "export"]


@pytest.mark.parametrize("command", COMMANDS)
def test_an_output_under_a_file_is_exit_2_naming_the_path(tmp_path, capsys, command):
    """Issue 32: an unwritable --out was `internal error: NotADirectoryError`, exit 1."""
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    out = str(blocker / "out")
    assert cli.main(_unwritable_argv(command, out)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "internal error" not in err
    assert f"{blocker} is a file" in err and ("--json" if command == "bench" else "--out") in err


@pytest.mark.skipif(os.geteuid() != 0 and not Path("/sys").is_dir(), reason="needs /sys")
def test_an_output_without_permission_is_exit_2(tmp_path, capsys):
    """A folder nobody may create (a read-only or kernel file system; as root too)."""
    target = "/sys/uuv-casadi-out" if os.geteuid() == 0 else str(tmp_path / "ro" / "out")
    if os.geteuid() != 0:
        (tmp_path / "ro").mkdir()
        (tmp_path / "ro").chmod(0o500)
    assert cli.main(["run", str(PAPER), "--out", target]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"cannot create the folder {target}" in err


def test_examples_into_a_file_is_exit_2(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    assert cli.main(["examples", str(blocker / "x")]) == 2
    assert f"DIR: cannot create the folder {blocker / 'x'}: {blocker} is a file" in (
        capsys.readouterr().err
    )


@pytest.mark.parametrize(
    ("error", "code"),
    [
        (PermissionError(13, "Permission denied", "/data/run/metrics.json"), 2),
        (OSError(28, "No space left on device", "/data/run/run.mcap"), 2),
        (OSError(5, "Input/output error"), 1),  # no file named: not known to be the user's
    ],
)
def test_a_file_the_environment_refuses_mid_command_is_one_line(monkeypatch, capsys, error, code):
    """Past the up-front checks (a disk that fills, a folder made read-only meanwhile): the
    path and the reason, exit 2, never `internal error: PermissionError`."""

    def refuse(args):
        raise error

    monkeypatch.setattr(cli, "_cmd_check", refuse)
    assert cli.main(["check", str(PAPER)]) == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    if code == 2:
        assert err == f"uuv-casadi: error: {error.filename}: {error.strerror}\n"
    else:
        assert "internal error" in err
