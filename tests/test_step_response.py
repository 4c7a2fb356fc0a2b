"""The 4-DOF step test (Fig. 10/11): the lag in the prediction model is what matters; a
step-test file is a scenario (its vehicle, ``base:``) with a ``step_test:`` section."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import pytest

from uuv_casadi.discretisation.hold import Hold, Method
from uuv_casadi.errors import ConfigError
from uuv_casadi.simulation.step_response import StepTest, load_step_test, run_step_test

from .conftest import PAPER, ROOT

STEP_TEST = ROOT / "configs" / "step_test.yaml"
BLUEROV2_STEP_TEST = ROOT / "configs" / "bluerov2_step_test.yaml"


def _shortened(test: StepTest, duration_s: float) -> StepTest:
    return dataclasses.replace(test, config=dataclasses.replace(test.config, duration_s=duration_s))


def test_improved_model_predicts_better_than_traditional():
    test = load_step_test(STEP_TEST)
    assert test.vehicle.name == "han2025_uuv"  # the paper scenario's, through `base:`
    assert test.prediction.discretisation is Method.SERIES and test.prediction.hold is Hold.ZOH
    result = run_step_test(_shortened(test, 60.0))
    v = result["variants"]
    # The plant's 7 s thruster lag: a model without it mispredicts the heading and the
    # lateral response over a 6 s horizon by a factor of about two or more.
    assert v["improved"]["rms_psi_deg"] < 0.5 * v["traditional"]["rms_psi_deg"]
    assert v["improved"]["rms_y_m"] < 0.7 * v["traditional"]["rms_y_m"]
    # The paper's divide-by-u restoring term is guarded at |u| < 0.05 m/s, where the step
    # test spends its time; the sinc factorisation is exact there.
    assert v["improved"]["rms_z_m"] < v["improved_paper_restoring"]["rms_z_m"]
    assert all(x["predictions"] > 0 for x in v.values())


def test_bluerov2_step_test_flies_its_six_dof_vehicle():
    """The BlueROV2's file: its vehicle (six commanded DOFs, derived PID gains and force
    limits), its scenario's exact discretisation and plant step; the PID settles the 0.6 m
    steps to within 2 cm in 60 s and the lag-aware models predict the heading better."""
    test = load_step_test(BLUEROV2_STEP_TEST)
    assert test.vehicle.name == "bluerov2_heavy"
    assert test.prediction.discretisation is Method.EXACT and test.plant_step_s == 0.01
    result = run_step_test(test)
    assert max(abs(e) for e in result["final_pose_error"][:3]) < 0.02
    v = result["variants"]
    assert v["improved"]["rms_psi_deg"] < 0.5 * v["traditional"]["rms_psi_deg"]
    assert all(x["predictions"] > 0 for x in v.values())


def _write(tmp_path, text: str):
    path = tmp_path / "step.yaml"
    path.write_text(f"base: {PAPER}\n{text}")
    return path


_SECTION = "step_test:\n  start_m: [0, 0, 9]\n  step_m: [1, 1, 1]\n"


@pytest.mark.parametrize(
    ("text", "key"),
    [
        (_SECTION + "  stpe_m: [1, 1, 1]\n", "step_test.stpe_m"),
        (_SECTION + "simulaton: {}\n", "simulaton"),
        ("title: no test\n", "step_test"),
        ("step_test:\n  start_m: [0, 0, 9]\n", "step_test.step_m"),
        (_SECTION + "  pid: {dt: 0.1, max_force: [1, 2, 3]}\n", "step_test.pid.max_force"),
        (_SECTION + "  pid: {dt: 0.2}\n", "step_test.pid"),
    ],
    ids=["unknown-test-key", "unknown-scenario-key", "no-section", "missing", "limits", "pid-dt"],
)
def test_bad_step_test_file_is_one_line_config_error(tmp_path, text, key):
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_step_test(path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message and key in message, message


def test_cli_default_is_the_shipped_file_from_any_directory(tmp_path):
    """Without CONFIG the command reads the packaged configs/step_test.yaml, wherever it
    runs (the output lands under the working directory)."""
    proc = subprocess.run(
        [sys.executable, "-m", "uuv_casadi.cli", "steptest", "--out", "out"],
        cwd=tmp_path, capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "| improved |" in proc.stdout
    assert (tmp_path / "out" / "step_test.json").is_file()
