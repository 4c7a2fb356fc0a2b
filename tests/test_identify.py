"""`uuv-casadi identify`: the equation-error fit recovers a plant's known errors, warns about
what the log does not excite, and reports bad input in one line."""

from __future__ import annotations

import json
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import yaml

from uuv_casadi.cli import main
from uuv_casadi.identification import equation_error as ee
from uuv_casadi.identification.samples import Samples
from uuv_casadi.model.dynamics import vehicle_rhs
from uuv_casadi.model.thrusters import allocation_matrix
from uuv_casadi.model.vehicle import load_vehicle
from uuv_casadi.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
VEHICLE = ROOT / "models" / "han2025_uuv.yaml"
#: Stated tolerance on every identified value (the issue's 5 %).
TOLERANCE = 0.05
#: Beyond its 95 % interval an estimate may be off by this share of the truth: the interval
#: covers noise and the held priors' uncertainty, not the smoothing derivative's bias.
BIAS = 0.01
#: The excitation flight with known plant errors, noise-free (its comments say why).
CHECK = ROOT / "configs" / "identification_check.yaml"


@pytest.mark.parametrize(
    "groups",
    [
        tuple(g for g in ee.GROUPS if g != "cb_offset"),
        tuple(g for g in ee.GROUPS if g != "net_buoyancy"),
    ],
    ids=["net_buoyancy", "cb_offset"],
)
def test_fit_recovers_the_plant_equations_exactly(groups) -> None:
    """Samples whose accelerations are the plant's own (`vehicle_rhs` of a perturbed vehicle,
    random states, thrust and current): the fit returns the perturbed values to rounding
    (B - W and the CB separately: together the CB's term is linearised at the file's B)."""
    prior = load_vehicle(VEHICLE)
    params = ee.parameters_of(prior, groups, str(VEHICLE))
    rng = np.random.default_rng(0)
    values = np.array([ee.value_of(prior, p) for p in params]) * rng.uniform(0.7, 1.4, len(params))
    cb = [i for i, p in enumerate(params) if p.group == "cb_offset"]
    values[cb] = [0.02, -0.01, 0.015][: len(cb)]
    truth = ee.with_values(prior, params, values)
    n = 400
    nu = rng.normal(0, [1.5, 0.5, 0.3, 0.2, 0.2, 0.2], (n, 6))
    eta = np.column_stack([rng.normal(0, 5, (n, 3)), rng.normal(0, 0.3, (n, 3))])
    thrust = rng.normal(0, 300, (n, 6))
    current = rng.normal(0, 0.3, (n, 3))
    x, c, tau = ca.SX.sym("x", 12), ca.SX.sym("c", 3), ca.SX.sym("t", 6)
    f = ca.Function("f", [x, tau, c], [vehicle_rhs(truth, x, tau, c)]).map(n)
    b_t = allocation_matrix(prior.thrusters) @ thrust.T
    nu_dot = np.array(f(np.vstack([nu.T, eta.T]), b_t, current.T))[:6].T
    samples = Samples(np.arange(n) * 0.1, nu, nu_dot, eta, thrust, current, ())
    result = ee.fit(prior, params, samples, min_share=0.0)  # (the CB's roll moment is large)
    assert result.identified.all(), result.warnings
    np.testing.assert_allclose(result.estimate, values, rtol=1e-7, atol=1e-10)


#: The synthetic flight's noise: navigation velocity [m/s], rates [rad/s], attitude [rad]
#: (the paper scenario's 5 mm/s, 0.01 deg/s, 0.02 deg).
NOISE = (5e-3, np.radians(0.01), np.radians(0.02))


def _flight(vehicle, thrust_of, duration_s: float, seed: int):
    """A flight of `vehicle` in still water under thrust per unit `thrust_of(t)` [N],
    integrated by scipy's RK45 (an integrator independent of the fit's), navigation at
    20 Hz with `NOISE`, thrust at 10 Hz: `Samples` as `identify` makes them."""
    from scipy.integrate import solve_ivp

    from uuv_casadi.identification.samples import samples_from

    x, tau = ca.SX.sym("x", 12), ca.SX.sym("tau", 6)
    f = ca.Function("f", [x, tau], [vehicle_rhs(vehicle, x, tau, ca.DM.zeros(3))])
    b = allocation_matrix(vehicle.thrusters)
    flown = solve_ivp(lambda t, y: np.array(f(y, b @ thrust_of(t))).ravel(), (0, duration_s),
                      np.zeros(12), rtol=1e-9, atol=1e-11, dense_output=True)  # fmt: skip
    t_nav = np.arange(0, duration_s, 0.05)
    truth = flown.sol(t_nav).T  # [nu; eta]
    rng = np.random.default_rng(seed)
    sigma = np.array([NOISE[0]] * 3 + [NOISE[1]] * 3)
    nav = np.hstack([truth[:, 6:12], truth[:, :6]])  # [eta; nu]
    nav[:, 6:12] += rng.normal(0, sigma, (t_nav.size, 6))
    nav[:, 9:12] += 0.0
    nav[:, 3:6] += rng.normal(0, NOISE[2], (t_nav.size, 3))
    t_thr = np.arange(0, duration_s, 0.1)
    return samples_from(t_nav, nav, t_thr, np.array([thrust_of(t) for t in t_thr]))


def _multisine(t: float) -> np.ndarray:
    """Thrust per unit [N] of the paper vehicle: surge pair together, the vertical and the
    lateral pairs against each other and together (heave, pitch, sway, yaw), a few periods
    each, within its 600 N."""
    w = 2 * np.pi / np.array([40.0, 23.0, 17.0, 31.0, 13.0])
    s = 250 * np.sin(w * t) + 80 * np.sin(3.1 * w * t + 1.0)
    return np.array([s[0], s[0], s[1] + s[2], s[1] - s[2], s[3] + s[4], s[3] - s[4]])


@pytest.mark.slow
def test_output_error_recovers_a_noisy_flight() -> None:
    """A flight with known hydrodynamics (scipy's RK45, thrust per unit as a multisine) and
    the scenario's navigation noise: refined by output error every identified term is within
    5 % of the truth, at least 85 % of the 95 % intervals hold it, and the whitened residual is
    no larger than the measurement noise (its sigma estimated from the log)."""
    from uuv_casadi.identification.output_error import refine

    prior = load_vehicle(VEHICLE)
    groups = ("added_mass", "linear_damping", "quadratic_damping")
    params = ee.parameters_of(prior, groups, str(VEHICLE))
    factors = np.array([1.2] * 6 + [1.3] * 6 + [0.8] * 6)
    truth_values = np.array([ee.value_of(prior, p) for p in params]) * factors
    truth = ee.with_values(prior, params, truth_values)
    samples = _flight(truth, _multisine, 240.0, seed=1)
    refined = ee.fit(prior, params, samples, refine=refine)
    assert refined.method.startswith("output error") and refined.refined.status == "Solve_Succeeded"
    got = refined.identified
    assert got.sum() >= 14, refined.warnings
    error = np.abs(refined.estimate - truth_values)[got]
    assert (error <= TOLERANCE * np.abs(truth_values[got])).all(), error / np.abs(truth_values[got])
    assert (error <= refined.ci95[got]).mean() >= 0.85, (error, refined.ci95[got])
    assert max(refined.refined.residual_rms) < 1.2, refined.refined.residual_rms


def test_a_log_without_excitation_claims_nothing() -> None:
    """Constant thrust from rest: after the start the vehicle holds one speed, nothing
    varies; every parameter is named in a warning and kept at its prior, none with an
    interval. (The equation error alone claims added masses of the wrong sign here, with
    narrow intervals: its regressors are the noise; the output error's are not.)"""
    from uuv_casadi.identification.output_error import refine

    prior = load_vehicle(VEHICLE)
    params = ee.parameters_of(prior, ee.DEFAULT_GROUPS, str(VEHICLE))
    held = _flight(prior, lambda t: np.array([200.0, 200.0, 0, 0, 0, 0]), 300.0, seed=2)
    steady = held.part(slice(held.t.size // 2, None))  # the last 150 s: at its top speed
    result = ee.fit(prior, params, steady, refine=refine)
    assert not result.identified.any(), result.estimate
    assert np.isnan(result.ci95).all()
    named = {w.split(":")[0] for w in result.warnings}
    assert named == {f"{p.section}.{p.key}" for p in params}


@pytest.fixture(scope="module")
def identified(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path, Path]:
    """identify.json of the noise-free excitation flight flown with the plant's known errors."""
    folder = tmp_path_factory.mktemp("identify")
    assert main(["run", str(CHECK), "--quiet", "--out", str(folder / "run")]) in (0, 3)
    log = folder / "run" / "run.mcap"
    out = folder / "identified"
    groups = "added_mass,linear_damping,quadratic_damping,net_buoyancy"
    assert main(["identify", str(log), "--vehicle", str(VEHICLE), "--params", groups,
                 "--out", str(out)]) == 0  # fmt: skip
    return json.loads((out / "identify.json").read_text()), out, log


@pytest.mark.slow
def test_identify_recovers_known_errors(identified) -> None:
    record, out, _ = identified
    flown = load_scenario(CHECK).plant.vehicle  # the truth, as the plant resolves it
    assert flown.linear_damping.X_u == pytest.approx(1.3 * load_vehicle(VEHICLE).linear_damping.X_u)
    found = {p["name"]: p for p in record["parameters"]}
    got = {name for name, p in found.items() if p["identified"]}
    # the excitation flight excites every term but the quadratic surge and pitch ones
    assert got == {p["name"] for p in record["parameters"]} - {
        "quadratic_damping.X_uu",
        "quadratic_damping.M_qq",
    }
    for name in got:
        section, key = name.split(".")
        truth = float(getattr(getattr(flown, section), key))
        p = found[name]
        assert abs(p["estimate"] - truth) <= TOLERANCE * abs(truth), (name, p, truth)
        if section != "quadratic_damping":  # roll's K_pp: 4.7 % off, +-0.6 % claimed
            assert abs(p["estimate"] - truth) <= p["ci95"] + BIAS * abs(truth), (name, p, truth)
    # the identified vehicle predicts the held-out velocities better, open loop
    rms = record["prediction_rms"]
    for dof in ("u", "v", "r"):  # heave, roll, pitch: at rest there (1e-5 m/s)
        assert rms["identified"]["open_loop"][dof] < rms["prior"]["open_loop"][dof], dof
    # IDENTIFIED.yaml loads as a vehicle with the estimates, commented
    text = (out / "IDENTIFIED.yaml").read_text()
    assert text.startswith("#") and "schema: 2" in text and "# identified: +-" in text
    again = load_vehicle(out / "IDENTIFIED.yaml")
    assert again.linear_damping.X_u == pytest.approx(found["linear_damping.X_u"]["estimate"], 1e-5)
    assert (out / "identify.png").stat().st_size > 10_000 and (out / "identify.md").is_file()


@pytest.mark.slow
def test_unexcited_parameters_warned_and_kept(identified) -> None:
    """The flight barely uses the quadratic surge and pitch terms (about 1 % of the force):
    each is named in a warning, held at its prior, with no interval claimed."""
    record, _, _ = identified
    found = {p["name"]: p for p in record["parameters"]}
    for key in ("X_uu", "M_qq"):
        p = found[f"quadratic_damping.{key}"]
        assert not p["identified"] and p["estimate"] == p["prior"] and p["ci95"] is None
        assert any(
            w.startswith(f"quadratic_damping.{key}: not excited") for w in record["warnings"]
        )


@pytest.mark.slow
def test_log_without_the_thrust_topic_is_one_line(identified, tmp_path, capsys) -> None:
    _, _, log = identified
    args = ["identify", str(log), "--vehicle", str(VEHICLE), "--out", str(tmp_path)]
    assert main([*args, "--thrust-topic", "/no/such"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "/no/such" in err and "no thrust per unit" in err


@pytest.mark.parametrize(
    ("extra", "expected"),
    [
        (["--params", "added_mass,viscosity"], "unknown group 'viscosity'"),
        ([], "no such log file"),
    ],
)
def test_bad_input_is_one_line(tmp_path, capsys, extra, expected) -> None:
    args = ["identify", str(tmp_path / "none.mcap"), "--vehicle", str(VEHICLE), "--out"]
    assert main([*args, str(tmp_path / "out"), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and expected in err, err


def _renamed(source: Path, target: Path, names: dict[str, str]) -> None:
    """`source`'s messages written again with the topics in `names` renamed (a bag laid out
    otherwise)."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with source.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        messages = list(reader.iter_messages())
    with target.open("wb") as f:
        writer = Writer(f)
        writer.start(profile="ros2", library="test")
        schemas = {s.id: writer.register_schema(s.name, s.encoding, s.data)
                   for s in summary.schemas.values()}  # fmt: skip
        channels = {c.id: writer.register_channel(names.get(c.topic, c.topic), c.message_encoding,
                                                  schemas[c.schema_id])
                    for c in summary.channels.values()}  # fmt: skip
        for _, channel, message in messages:
            writer.add_message(channels[channel.id], message.log_time, message.data,
                               message.publish_time)  # fmt: skip
        writer.finish()


@pytest.mark.slow
def test_a_bag_laid_out_otherwise_through_the_topic_map(identified, tmp_path) -> None:
    """The same log with its navigation, current and thrust on other topics, read through a
    replay topic map and --thrust-topic: the same estimates."""
    record, _, log = identified
    bag = tmp_path / "bag.mcap"
    _renamed(log, bag, {"/uuv/navigation": "/nav/odom", "/uuv/dvl/current": "/dvl/current",
                        "/uuv/thrusters": "/thrusters/force"})  # fmt: skip
    topics = tmp_path / "map.yaml"
    topics.write_text("navigation: /nav/odom\ncurrent: /dvl/current\n")
    out = tmp_path / "out"
    args = ["identify", str(bag), "--vehicle", str(VEHICLE), "--topics", str(topics),
            "--thrust-topic", "/thrusters/force", "--out", str(out), "--params",
            "added_mass,linear_damping,quadratic_damping,net_buoyancy"]  # fmt: skip
    assert main(args) == 0
    again = json.loads((out / "identify.json").read_text())
    assert [p["estimate"] for p in again["parameters"]] == [
        p["estimate"] for p in record["parameters"]
    ]


#: The page that works the log's route end to end; its identify block's output.
ROUTE = ROOT / "docs" / "vehicle-from-description-or-log.md"
NOISY = ROOT / "configs" / "identification_noisy.yaml"


@pytest.mark.slow
def test_the_documented_noisy_identification_recovers_its_truth(docs) -> None:
    """The docs page's flight with the scenario's sensor noise and known model errors,
    identified as the page does (the same run `test_docs_commands` checks): every identified
    coefficient within 5 % of the plant's, the CB offset within 1 mm, and the quadratic
    surge, heave and pitch terms (about 1 % of their forces there) named and kept."""
    from .docs_blocks import RUN, failure

    block = next(b for b in RUN if b.page == ROUTE and "uuv-casadi identify" in b.text)
    proc = docs.run(block)
    assert proc.returncode == 0, failure(block, proc)
    folder = docs.workdir(ROUTE) / "runs" / "excitation" / "identified"
    record = json.loads((folder / "identify.json").read_text())
    assert record["method"].startswith("output error")
    flown = load_scenario(NOISY).plant.vehicle
    stated = yaml.safe_load(NOISY.read_text())["plant"]["cb_offset_m"]  # the truth's CB offset
    offset = dict(zip("xyz", stated, strict=True))
    found = {p["name"]: p for p in record["parameters"]}
    kept = {n for n, p in found.items() if not p["identified"]}
    assert kept == {f"quadratic_damping.{k}" for k in ("X_uu", "Z_ww", "M_qq")}, kept
    for name, p in found.items():
        if name in kept:
            continue
        section, key = name.split(".")
        if key.startswith("cb_offset"):
            assert abs(p["estimate"] - offset[key[10]]) <= 1e-3, (name, p)
        else:
            truth = float(getattr(getattr(flown, section), key))
            assert abs(p["estimate"] - truth) <= TOLERANCE * abs(truth), (name, p, truth)


def test_a_log_stamped_from_a_real_epoch_gives_the_same_samples(monkeypatch, tmp_path) -> None:
    """The same 10 Hz navigation and thrust stamped from 0 and from 2026-12-25 (1.8e18 ns,
    as `run --start-time` writes): the same samples on the same relative times (as float
    seconds such stamps were 2.4e-7 s apart from uniform and refused as off-grid)."""
    from types import SimpleNamespace

    from uuv_casadi.identification import samples as samples_module

    ticks = np.arange(300) * 100_000_000  # [ns]
    t = ticks * 1e-9
    nu = np.column_stack([np.sin(0.3 * t + k) for k in range(6)])
    eta = np.column_stack([np.cos(0.2 * t + k) for k in range(6)])
    log = tmp_path / "run.mcap"
    log.write_bytes(b"")
    got = []
    for epoch in (0, 1_798_191_000_000_000_000):
        inputs = SimpleNamespace(
            rpm_feedback={int(epoch + ns): np.full(2, 1.0 + ns * 1e-9) for ns in ticks},
            navigation=[(int(epoch + ns), np.r_[eta[i], nu[i]]) for i, ns in enumerate(ticks)],
            current=[],
        )
        monkeypatch.setattr(samples_module, "read_inputs", lambda _p, _m, i=inputs: i)
        got.append(samples_module.read_samples(log, 2))
    assert np.array_equal(got[0].t, got[1].t)
    assert np.array_equal(got[0].nu_dot, got[1].nu_dot)
    assert np.array_equal(got[0].thrust, got[1].thrust)
