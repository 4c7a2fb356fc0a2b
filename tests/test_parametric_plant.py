"""The parametric plant (`model.plant.parametric_plant`): one Function whose truth numbers
are an input theta equals, at theta of any perturbed vehicle of the structure, the plant
built from that vehicle with its numbers as constants (`build_plant`, the independent
reference: another graph, M solved rather than M^-1 multiplied); theta of the nominal
vehicle gives the nominal plant; another structure is refused; and a campaign's perturbed
trials share one integrator grid (built, hence compiled, once)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from uuv_casadi.campaign.trials import replay_scenario
from uuv_casadi.model.plant import (
    ParametricStructureError,
    build_plant,
    parametric_plant,
    truth_parameters,
    with_truth,
)
from uuv_casadi.model.vehicle import load_vehicle
from uuv_casadi.scenario import load_scenario
from uuv_casadi.scenario.plant_truth import (
    PlantConfig,
    ThrusterError,
    ThrustersError,
    flown_plant,
    resolve_plant,
)
from uuv_casadi.simulation import plant_integrator as integrator_module
from uuv_casadi.simulation.mission_loop import plant_integrator

from .conftest import ROOT

PAPER_VEHICLE = ROOT / "models" / "han2025_uuv.yaml"
HEAVY = ROOT / "models" / "bluerov2_heavy.yaml"
TABLE3 = ROOT / "configs" / "montecarlo_table3.yaml"
MODEL_ERROR = """campaign:
  model_error:
    added_mass: [0.7, 1.3]
    linear_damping: [0.7, 1.3]
    quadratic_damping: [0.7, 1.3]
    thruster_efficiency: [0.8, 1.0]
    net_buoyancy_pct: [-2.0, 2.0]
"""


def _full_matrices(vehicle):
    """`vehicle` with a full symmetric positive-definite M_A (sway-yaw, heave-pitch and
    random couplings) and a full linear damping matrix, CG off the origin."""
    rng = np.random.default_rng(11)
    m_a = vehicle.added_mass_matrix_array.copy()
    coupling = rng.normal(0, 1, (6, 6))
    m_a += 5 * (coupling + coupling.T)
    m_a[1, 5] = m_a[5, 1] = 120.0
    m_a[2, 4] = m_a[4, 2] = -80.0
    d_l = vehicle.linear_damping_matrix_array + 10 * rng.normal(0, 1, (6, 6))
    rb = dataclasses.replace(vehicle.rigid_body, cg_m=(0.03, -0.01, 0.05))
    return dataclasses.replace(
        vehicle,
        rigid_body=rb,
        added_mass=None,
        added_mass_matrix=tuple(map(tuple, m_a)),
        linear_damping=None,
        linear_damping_matrix=tuple(map(tuple, d_l)),
    )


def _vehicles():
    paper = load_vehicle(PAPER_VEHICLE)
    return {"paper": paper, "heavy": load_vehicle(HEAVY), "full": _full_matrices(paper)}


VEHICLES = _vehicles()


def _perturbed(vehicle, rng: np.random.Generator):
    """A random truth of `vehicle`'s structure by every group of the ``plant:`` section
    (a CG offset only where the CG is off the origin already)."""
    names = [u.name for u in vehicle.thrusters.units]
    scale = lambda n: tuple(float(k) for k in rng.uniform(0.6, 1.4, n))  # noqa: E731
    units = {
        name: ThrusterError(
            forward_efficiency=float(rng.uniform(0.7, 1.0)),
            reverse_efficiency=float(rng.uniform(0.6, 1.0)),
            lag_time_scale=float(rng.uniform(0.7, 1.5)),
            dead_band_N=float(rng.uniform(0, 3)),
        )
        for name in names
    }
    vertical = (0.0, 0.0, float(rng.uniform(-0.01, 0.01)))
    has_cg = any(vehicle.rigid_body.cg_m)  # an offset from a CG at the origin: another structure
    config = PlantConfig(
        mass_scale=float(rng.uniform(0.9, 1.1)),
        inertia_scale=float(rng.uniform(0.8, 1.2)),
        added_mass_scale=scale(6),
        linear_damping_scale=scale(6),
        quadratic_damping_scale=scale(6),
        cg_offset_m=vertical if has_cg else None,
        cb_offset_m=vertical,
        net_buoyancy_pct=float(rng.uniform(-2, 2)),
        thrusters=ThrustersError(units=units),
    )
    return resolve_plant(config, vehicle, "test.yaml", ROOT)


def _close(a, b, rtol: float = 1e-10) -> None:
    """|a - b| <= rtol |b| entrywise, with |b| floored at rtol x its largest entry."""
    a, b = np.asarray(a, dtype=float).ravel(), np.asarray(b, dtype=float).ravel()
    floor = np.maximum(np.abs(b), 1e-6 * np.abs(b).max())
    assert np.all(np.abs(a - b) <= rtol * floor), np.abs(a - b).max()


def _random_inputs(plant, rng: np.random.Generator):
    n = plant.n_thrusters
    x = rng.normal(size=plant.n_states) * np.r_[[0.5] * 6, [0.3] * 6, [1.0] * 2 * n]
    x[12 : 12 + n] *= 1500.0  # rpm
    x[12 + n :] *= 500.0  # rpm rate
    return x, 100 * rng.normal(size=n), 0.4 * rng.normal(size=3)


@pytest.mark.parametrize("which", sorted(VEHICLES))
def test_the_parametric_rhs_at_theta_is_the_plant_built_from_the_truth(which):
    vehicle = VEHICLES[which]
    rng = np.random.default_rng(5)
    parametric, faulty = parametric_plant(vehicle), parametric_plant(vehicle, faults=True)
    n = parametric.n_thrusters
    for _ in range(3):
        truth = _perturbed(vehicle, rng)
        assert truth.vehicle != vehicle and truth.dead_band_N is not None
        theta = truth_parameters(vehicle, truth.vehicle, truth.dead_band_N)
        own = build_plant(truth.vehicle, vehicle, truth.dead_band_N)
        own_faulty = build_plant(truth.vehicle, vehicle, truth.dead_band_N, faults=True)
        for _ in range(4):
            x, thrust, current = _random_inputs(parametric, rng)
            _close(parametric.rhs(x, thrust, current, theta), own.rhs(x, thrust, current))
            _close(parametric.thrust(x, theta), own.thrust(x))
            assert np.array_equal(np.array(parametric.forces(x)), np.array(own.forces(x)))
            fault = np.r_[rng.uniform(0, 1, n), rng.integers(0, 2, n), 50 * rng.normal()]
            _close(
                faulty.rhs(x, thrust, current, theta, fault),
                own_faulty.rhs(x, thrust, current, fault),
            )
        differs = np.array(own.rhs(x, thrust, current)) - np.array(
            build_plant(vehicle).rhs(x, thrust, current)
        )
        assert np.abs(differs[:6]).max() > 1e-6  # the truth really is another vehicle


@pytest.mark.parametrize("which", sorted(VEHICLES))
def test_theta_of_the_nominal_vehicle_is_the_nominal_plant(which):
    vehicle = VEHICLES[which]
    nominal = build_plant(vehicle)
    bound = with_truth(parametric_plant(vehicle), truth_parameters(vehicle, vehicle))
    rng = np.random.default_rng(2)
    for _ in range(5):
        x, thrust, current = _random_inputs(nominal, rng)
        _close(bound.rhs(x, thrust, current), nominal.rhs(x, thrust, current), 1e-12)
        _close(bound.thrust(x), nominal.thrust(x), 1e-15)
    batch = np.stack([_random_inputs(nominal, rng)[0] for _ in range(3)], axis=1)
    _close(bound.thrust(batch), nominal.thrust(batch), 1e-15)  # the log's batch call


def test_another_structure_keeps_its_own_plant():
    paper = VEHICLES["paper"]
    full = VEHICLES["full"]
    coupled = dataclasses.replace(full, rigid_body=paper.rigid_body)
    with pytest.raises(ParametricStructureError, match="added_mass"):
        truth_parameters(paper, coupled)  # M_A non-zero where the paper's is zero
    units = list(paper.thrusters.units)
    units[0] = dataclasses.replace(units[0], position_m=(0.0, 0.1, 0.05))
    moved = dataclasses.replace(
        paper, thrusters=dataclasses.replace(paper.thrusters, units=tuple(units))
    )
    with pytest.raises(ParametricStructureError, match="geometry"):
        truth_parameters(paper, moved)
    assert len(truth_parameters(full, paper)) == parametric_plant(full).theta_size  # a subset
    offset = resolve_plant(PlantConfig(cg_offset_m=(0.0, 0.0, 0.01)), paper, "t.yaml", ROOT)
    with pytest.raises(ParametricStructureError, match="cg_m"):
        truth_parameters(paper, offset.vehicle)


def _trials(tmp_path, count: int):
    """The first `count` trials of the Table-3 campaign with the issue's model errors."""
    path = tmp_path / "model_error.yaml"
    path.write_text(f"schema: 2\nbase: {TABLE3}\n{MODEL_ERROR}")
    scenario = load_scenario(path)
    return [replay_scenario(scenario, i)[0] for i in range(count)]


def test_a_campaigns_perturbed_trials_build_one_plant_grid(tmp_path, monkeypatch):
    """Three model-error trials of the Table-3 campaign: three truths, one cache name and
    one grid built (a compiled plant would be compiled once); each trial's grid flies its
    own truth (equal to its own plant's integrator)."""
    built: list[tuple[int, int]] = []
    original = integrator_module.PlantIntegrator._function

    def counting(self, steps, outputs):
        built.append((steps, outputs))
        return original(self, steps, outputs)

    monkeypatch.setattr(integrator_module.PlantIntegrator, "_function", counting)
    monkeypatch.setattr(integrator_module, "_GRIDS", integrator_module.BuildCache(16))
    trials = _trials(tmp_path, 3)
    names = {flown_plant(t)[1] for t in trials}
    thetas = [flown_plant(t)[0].theta for t in trials]
    assert len(names) == 1 and all(theta is not None for theta in thetas)
    assert not np.array_equal(thetas[0], thetas[1])
    n = len(trials[0].vehicle.thrusters.units)
    x = np.zeros(12 + 2 * n)
    x[0], x[8] = 0.5, 6.0
    command = np.full(n, 80.0)
    for trial in trials:
        shared = plant_integrator(_in_vm(trial))
        states = shared.advance_grid(x, command, command, np.zeros(3), 0.5, 5)
        truth = trial.plant
        own = integrator_module.PlantIntegrator(
            build_plant(truth.vehicle, trial.vehicle, truth.dead_band_N), shared.max_step_s
        )
        expected = own.advance_grid(x, command, command, np.zeros(3), 0.5, 5)
        _close(states, expected, 1e-9)
    assert len(built) == 1 + 3  # the shared grid once; each trial's own reference once


def _in_vm(scenario):
    """`scenario` with its plant in CasADi's VM (no C compiler needed)."""
    from uuv_casadi.formulation.solvers import Execution

    sim = dataclasses.replace(scenario.settings.simulation, plant_execution=Execution.CASADI)
    return dataclasses.replace(
        scenario, settings=dataclasses.replace(scenario.settings, simulation=sim)
    )
