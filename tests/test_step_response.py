"""The 4-DOF step test (Fig. 10/11): the lag in the prediction model is what matters."""

from __future__ import annotations

import dataclasses

from uuv_casadi.simulation.step_response import StepTestConfig, run_step_test


def test_improved_model_predicts_better_than_traditional(vehicle):
    result = run_step_test(vehicle, dataclasses.replace(StepTestConfig(), duration_s=60.0))
    v = result["variants"]
    # The plant's 7 s thruster lag: a model without it mispredicts the heading and the
    # lateral response over a 6 s horizon by a factor of about two or more.
    assert v["improved"]["rms_psi_deg"] < 0.5 * v["traditional"]["rms_psi_deg"]
    assert v["improved"]["rms_y_m"] < 0.7 * v["traditional"]["rms_y_m"]
    # The paper's divide-by-u restoring term is guarded at |u| < 0.05 m/s, where the step
    # test spends its time; the sinc factorisation is exact there.
    assert v["improved"]["rms_z_m"] < v["improved_paper_restoring"]["rms_z_m"]
    assert all(x["predictions"] > 0 for x in v.values())
