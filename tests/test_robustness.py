"""Model errors as a campaign axis, and the robustness sweep: a campaign's ``model_error``
draws fly plants that differ from the model by exactly what each row records, leave every
other draw (and a campaign without them) unchanged, and `uuv-casadi robustness` writes its
table, figure and page with Wilson intervals that match the closed form."""

from __future__ import annotations

import csv
import dataclasses
import math

import numpy as np
import pytest

from uuv_casadi.campaign.figures import plot_robustness
from uuv_casadi.campaign.robustness import (
    level_campaign,
    parse_groups,
    run_robustness,
    sweep_campaigns,
)
from uuv_casadi.campaign.runner import TrialLog, trial_columns
from uuv_casadi.campaign.summary import most_sensitive, wilson_interval
from uuv_casadi.campaign.trials import (
    ERROR_DIGITS,
    drawn_values,
    run_trial,
    trial_parameters,
    trial_scenario,
)
from uuv_casadi.cli import main
from uuv_casadi.errors import ConfigError
from uuv_casadi.scenario import load_scenario
from uuv_casadi.scenario.sampling import ModelErrorSampling

from .conftest import ROOT

TABLE3 = ROOT / "configs" / "montecarlo_table3.yaml"
ISSUE_33 = ModelErrorSampling(
    added_mass=(0.7, 1.3),
    linear_damping=(0.7, 1.3),
    quadratic_damping=(0.7, 1.3),
    thruster_efficiency=(0.8, 1.0),
    net_buoyancy_pct=(-2.0, 2.0),
)


@pytest.fixture(scope="module")
def table3():
    return load_scenario(TABLE3)


def _with_errors(scenario, errors):
    campaign = dataclasses.replace(scenario.settings.campaign, model_error=errors)
    return dataclasses.replace(
        scenario, settings=dataclasses.replace(scenario.settings, campaign=campaign)
    )


def _short(tmp_path, extra: str = "", name: str = "short.yaml"):
    """The paper scenario, 10 s, everything in CasADi's VM (nothing to compile)."""
    path = tmp_path / name
    path.write_text(
        f"base: {ROOT / 'configs' / 'paper_docking.yaml'}\n"
        "simulation: {duration_s: 10.0, plant_execution: casadi}\n"
        "controllers: {qlpv_backend: casadi}\n" + extra
    )
    return path


def test_model_errors_leave_every_other_draw_unchanged(table3):
    campaign = table3.settings.campaign
    units = len(table3.vehicle.thrusters.units)
    with_errors = dataclasses.replace(campaign, model_error=ISSUE_33)
    empty = dataclasses.replace(campaign, model_error=ModelErrorSampling())
    for index in (0, 7, 199):
        plain = trial_parameters(campaign, index, units)
        drawn = trial_parameters(with_errors, index, units)
        assert {k: drawn[k] for k in plain} == plain
        assert trial_parameters(empty, index, units) == plain
    assert trial_columns(empty) == trial_columns(campaign)
    # one group more leaves the other groups' draws as they were
    fewer = dataclasses.replace(ISSUE_33, quadratic_damping=None, thruster_efficiency=None)
    a = trial_parameters(dataclasses.replace(campaign, model_error=fewer), 3, units)
    b = trial_parameters(with_errors, 3, units)
    assert a["added_mass_scale"] == b["added_mass_scale"]
    assert a["net_buoyancy_pct"] == b["net_buoyancy_pct"]


def test_without_model_errors_a_trial_row_is_the_same(tmp_path):
    campaign = "campaign: {seed: 4, uuv_start_offset: {x_m: [-0.5, 0.5]}}\n"
    plain = run_trial(str(_short(tmp_path, campaign, "a.yaml")), 1, "pid")
    empty = campaign.replace("}}", "}, model_error: {}}")
    same = run_trial(str(_short(tmp_path, empty, "b.yaml")), 1, "pid")
    assert plain["error"] is None
    for row in (plain, same):
        row.pop("wall_time_s")
        row.pop("solve_ms_median"), row.pop("solve_ms_p99")
    assert same == plain
    scenario = load_scenario(tmp_path / "b.yaml")
    trial, _ = trial_scenario(scenario, trial_parameters(scenario.settings.campaign, 1, 6))
    assert trial.plant is None  # the model's own plant, under its own cache name


def test_each_trial_flies_the_plant_its_row_records(table3):
    scenario = _with_errors(table3, ISSUE_33)
    nominal = scenario.vehicle
    thr = nominal.thrusters
    units = len(thr.units)
    seen = []
    for index in (0, 1, 2):
        params = trial_parameters(scenario.settings.campaign, index, units)
        flown = trial_scenario(scenario, params)[0].plant.vehicle
        k_a, k_l, k_q, eff = (
            np.array(drawn_values(params[c]))
            for c in (
                "added_mass_scale",
                "linear_damping_scale",
                "quadratic_damping_scale",
                "thruster_efficiency",
            )
        )
        assert k_a.size == k_l.size == k_q.size == 6 and eff.size == units
        for k, (lo, hi) in ((k_a, (0.7, 1.3)), (k_l, (0.7, 1.3)), (eff, (0.8, 1.0))):
            assert np.all((lo <= k) & (k <= hi)) and np.ptp(k) > 0  # each DOF on its own
            assert all(float(f"{v:.{ERROR_DIGITS}g}") == v for v in k)  # what the row says
        np.testing.assert_array_equal(
            np.diag(flown.added_mass_matrix_array), np.diag(nominal.added_mass_matrix_array) * k_a
        )
        np.testing.assert_array_equal(
            np.diag(flown.linear_damping_matrix_array),
            np.diag(nominal.linear_damping_matrix_array) * k_l,
        )
        np.testing.assert_array_equal(
            flown.quadratic_damping.vector(), nominal.quadratic_damping.vector() * k_q
        )
        np.testing.assert_allclose(flown.thrusters.upper_N, thr.upper_N * eff, rtol=1e-15)
        np.testing.assert_allclose(flown.thrusters.lower_N, thr.lower_N * eff, rtol=1e-15)
        pct = params["net_buoyancy_pct"]
        assert -2 <= pct <= 2
        expected = nominal.hydrostatics.net_buoyancy_N + pct / 100 * nominal.weight_N
        assert flown.hydrostatics.net_buoyancy_N == pytest.approx(expected, rel=1e-14)
        assert flown.rigid_body == nominal.rigid_body  # a group left out is the model's
        seen.append(params["added_mass_scale"])
    assert len(set(seen)) == 3  # every trial its own plant
    header = trial_parameters(scenario.settings.campaign, 0)  # no thruster count: not flown
    assert header["thruster_efficiency"] is None
    with pytest.raises(ValueError, match="thruster_efficiency: not drawn"):
        trial_scenario(scenario, header)


def test_levels_share_their_draws_and_e0_is_the_nominal_plant(table3):
    campaign = table3.settings.campaign
    levels = {e: level_campaign(campaign, ("added_mass", "linear_damping"), e) for e in (0.1, 0.4)}
    assert level_campaign(campaign, ("added_mass",), 0.0).model_error is None
    a, b = (trial_parameters(levels[e], 5, 6) for e in (0.1, 0.4))
    for column in ("added_mass_scale", "linear_damping_scale"):
        u_a = (np.array(drawn_values(a[column])) - 0.9) / 0.2
        u_b = (np.array(drawn_values(b[column])) - 0.6) / 0.8
        np.testing.assert_allclose(u_a, u_b, atol=1e-4)  # the same u, to the rounding
    assert a["mission_seed"] == b["mission_seed"]
    assert parse_groups("all,added_mass") == [
        ("all", ("added_mass", "linear_damping", "quadratic_damping")),
        ("added_mass", ("added_mass",)),
    ]


def test_every_line_starts_from_the_same_nominal_plant(table3):
    stated = ModelErrorSampling(added_mass=(0.7, 1.3), net_buoyancy_pct=(-1.0, 1.0))
    campaign = dataclasses.replace(table3.settings.campaign, model_error=stated)
    cells = sweep_campaigns(campaign, parse_groups("linear_damping,added_mass"), [0.0, 0.2])
    assert list(cells) == ["nominal", "linear_damping/e0.2", "added_mass/e0.2"]
    assert cells["nominal"].model_error == ModelErrorSampling(net_buoyancy_pct=(-1.0, 1.0))
    assert cells["linear_damping/e0.2"].model_error == ModelErrorSampling(
        linear_damping=(0.8, 1.2), net_buoyancy_pct=(-1.0, 1.0)
    )
    assert cells["added_mass/e0.2"].model_error.added_mass == (0.8, 1.2)


def test_a_draw_that_is_no_rigid_body_is_one_line_naming_the_group(table3):
    # the paper vehicle's moments (460, 1400, 1800 kg m^2) are near I_z <= I_x + I_y
    scenario = _with_errors(table3, ModelErrorSampling(inertia=(0.05, 5.0)))
    params = trial_parameters(scenario.settings.campaign, 0, 6)
    with pytest.raises(ConfigError) as info:
        trial_scenario(scenario, params)
    message = str(info.value)
    assert message.startswith(f"{TABLE3}: campaign.model_error: the drawn inertia: gives an ")
    assert "principal moment" in message and "\n" not in message


def _wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson (1927), written as the roots of (p - p_hat)^2 = z^2 p (1 - p) / n."""
    p_hat = k / n
    a, b, c = 1 + z * z / n, -(2 * p_hat + z * z / n), p_hat * p_hat
    root = math.sqrt(b * b - 4 * a * c)
    return (-b - root) / (2 * a), (-b + root) / (2 * a)


def test_a_tiny_sweep_writes_its_files(tmp_path):
    campaign = "campaign: {seed: 2, model_error: {net_buoyancy_pct: [1, 1]}}\n"
    config = _short(tmp_path, campaign)
    out = tmp_path / "sweep"
    result = run_robustness(
        config, [0.0, 0.3], 2, "all", "pid", out, workers=1, progress=False
    )  # fmt: skip
    for name in ("robustness.csv", "robustness.md", "robustness.png", "summary.html"):
        assert (out / name).stat().st_size > 0
    with (out / "robustness.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [(r["group"], float(r["level"])) for r in rows] == [("all", 0.0), ("all", 0.3)]
    for r in rows:
        k, n = int(r["docked"]), int(r["trials"])
        assert n == 2 and r["lost"] == "0" and r["errors"] == "0"
        lo, hi = _wilson(k, n)
        assert float(r["wilson_lo"]) == pytest.approx(max(lo, 0.0), abs=1e-9)
        assert float(r["wilson_hi"]) == pytest.approx(min(hi, 1.0), abs=1e-9)
    scenario = load_scenario(config)
    hydrodynamic = parse_groups("all")[0][1]
    columns = trial_columns(level_campaign(scenario.settings.campaign, hydrodynamic, 0))
    nominal = TrialLog(out / "nominal" / "trials.csv", columns).read()
    assert "added_mass_scale" not in nominal[0] and nominal[0]["net_buoyancy_pct"] == 1
    perturbed = list(csv.DictReader((out / "all" / "e0.3" / "trials.csv").open()))
    assert [r["mission_seed"] for r in perturbed] == [str(r["mission_seed"]) for r in nominal]
    level = level_campaign(scenario.settings.campaign, hydrodynamic, 0.3)
    for row in perturbed:  # the row read back gives the plant its trial flew
        drawn = trial_parameters(level, int(row["trial"]), 6)
        assert row["added_mass_scale"] == drawn["added_mass_scale"]
        a = trial_scenario(scenario, {**drawn, **{k: row[k] for k in drawn if "scale" in k}})
        b = trial_scenario(scenario, drawn)
        assert a[0].plant == b[0].plant
    page = (out / "summary.html").read_text()
    assert page.count("<img") >= 3 and "nominal" in page and "all/e0.3" in page
    assert result["lost"] == 0


def test_the_figure_takes_every_rate_from_0_to_1(tmp_path):
    rows = []
    for level, k in ((0.0, 10), (0.3, 7), (0.6, 0)):
        lo, hi = wilson_interval(k, 10)  # 10 of 10: hi is 1 - 1 ulp, below the rate
        rows.append(
            {"group": "all", "level": level, "trials": 10, "docked": k, "rate": k / 10,
             "wilson_lo": lo, "wilson_hi": hi, "terminal_xy_m_median": 0.02 if k else None}
        )  # fmt: skip
    assert plot_robustness(rows, tmp_path / "r.png") == [tmp_path / "r.png"]
    assert (tmp_path / "r.png").stat().st_size > 10_000


def test_the_sensitivity_line_names_the_lowest_rate():
    def row(group, level, k):
        lo, hi = wilson_interval(k, 10)
        return {"group": group, "level": level, "trials": 10, "rate": k / 10,
                "wilson_lo": lo, "wilson_hi": hi, "terminal_xy_m_median": 0.03}  # fmt: skip

    rows = [row("all", 0.0, 10), row("all", 0.9, 6), row("added_mass", 0.9, 9)]
    rows.append(row("thruster_efficiency", 0.9, 8))
    assert most_sensitive(rows) == (
        "At e = 0.9 the lowest success rate: all (60.0 % docked [31.3, 83.2]) (nominal "
        "100.0 %); of the groups one at a time, thruster_efficiency (80.0 % docked "
        "[49.0, 94.3])."
    )


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--levels", "0,1.5"], "--levels: expected levels 0 <= e < 1"),
        (["--levels", "0,a"], "--levels: expected numbers"),
        (["--groups", "damping"], "--groups: unknown group 'damping'"),
        (["--trials", "0"], "--trials: expected a positive number"),
        (["--controller", "lqr"], "--controller: unknown controller 'lqr'"),
    ],
)
def test_bad_sweep_input_is_one_line(tmp_path, capsys, args, expected):
    config = _short(tmp_path)
    out = tmp_path / "o"
    code = main(["robustness", str(config), "--trials", "1", *args, "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and expected in err and "\n" not in err
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize(
    ("section", "key"),
    [
        ("{thruster_efficiency: [-0.1, 1.0]}", "campaign.model_error.thruster_efficiency"),
        ("{added_mass: [1.3, 0.7]}", "campaign.model_error.added_mass"),
        ("{linear_damping: [-0.5, 1.0]}", "campaign.model_error.linear_damping"),
        ("{mass: [0.9, 11]}", "campaign.model_error.mass"),
        ("{damping: [0.9, 1.1]}", "campaign.model_error.damping"),
    ],
)
def test_a_bad_model_error_range_is_one_line_naming_file_and_key(tmp_path, capsys, section, key):
    config = _short(tmp_path, f"campaign: {{model_error: {section}}}\n")
    assert main(["check", str(config)]) == 2
    err = capsys.readouterr().err.strip()
    assert f"{config}: {key}:" in err and "\n" not in err
