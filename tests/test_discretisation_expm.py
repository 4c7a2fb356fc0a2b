"""The split exponential behind `discretisation: exact` (`discretisation.split_exponential`)
against scipy.linalg.expm of the whole augmented matrix: every shipped vehicle, FOH and
ZOH, random scheduling states in the range it is built for; the stiff 100 rad/s lag at
0.25 s (where the former 8-substep RK4 had a lag eigenvalue of 53.7); stable outside the
range too (its eigenvalues are exp(lambda dt) of the continuous model's)."""

from __future__ import annotations

import dataclasses
import math
import re

import casadi as ca
import numpy as np
import pytest
import scipy.linalg
from scipy.sparse.csgraph import connected_components

from uuv_casadi.discretisation.hold import Hold, Method
from uuv_casadi.discretisation.split_exponential import (
    THETA,
    SchedulingRange,
    _chains,
    split_states,
    squarings,
)
from uuv_casadi.errors import ConfigError, UserError
from uuv_casadi.formulation.condensing import discrete_model
from uuv_casadi.formulation.phase import PhaseSpec
from uuv_casadi.model.params import RpmLag
from uuv_casadi.model.vehicle import load_vehicle
from uuv_casadi.scheduling.qlpv import build_controller_model

from .conftest import ROOT as REPO


def _vehicle_files() -> list[str]:
    """Every shipped vehicle file (models/*.yaml that loads as a vehicle; not the motherships)."""
    names = []
    for path in sorted((REPO / "models").glob("*.yaml")):
        try:
            load_vehicle(path)
        except (ConfigError, UserError):
            continue
        names.append(path.name)
    return names


VEHICLES = _vehicle_files()
CASES = ((Hold.FOH, 0.25), (Hold.ZOH, 0.1))


def _reference(a: np.ndarray, b: np.ndarray, dt: float, hold: Hold):
    """(A, B0, B1) from scipy's expm of the augmented matrix (`discretisation.hold`)."""
    n, m = b.shape
    width = n + m if hold is Hold.ZOH else n + 2 * m
    big = np.zeros((width, width))
    big[:n, :n], big[:n, n : n + m] = a * dt, b * dt
    if hold is Hold.FOH:
        big[n : n + m, n + m :] = np.eye(m)
    top = scipy.linalg.expm(big)[:n]
    gamma2 = top[:, n + m :] if hold is Hold.FOH else np.zeros((n, m))
    return top[:, :n], top[:, n : n + m] - gamma2, gamma2


def _states(model, rng, scale: float, count: int):
    """`count` random (p, current) in `scale` x the default SchedulingRange."""
    rng_ = SchedulingRange()
    limits = {"u": rng_.speed_m_s, "v": rng_.speed_m_s, "w": rng_.speed_m_s}
    limits |= {"p": rng_.rate_rad_s, "q": rng_.rate_rad_s, "r": rng_.rate_rad_s}
    limits |= {"phi": rng_.tilt_rad, "theta": rng_.tilt_rad, "psi": math.pi}
    names = model.layout.names
    for _ in range(count):
        p = np.zeros(len(names))
        for i, name in enumerate(names):
            if name in limits:
                p[i] = scale * rng.uniform(-limits[name], limits[name])
            elif name in ("x", "y", "z"):
                p[i] = rng.uniform(-10, 10)
        current = rng.uniform(-1, 1, 3) * rng_.current_m_s / math.sqrt(3)
        yield p, current


def _worst(model, fn, dt, hold, states) -> float:
    worst = 0.0
    for p, current in states:
        a, b = np.asarray(model.a_matrix(p, current)), np.asarray(model.b_matrix(p))
        for got, ref in zip(fn(p, current), _reference(a, b, dt, hold), strict=True):
            if np.abs(ref).max() > 0:
                err = np.abs(np.asarray(got) - ref).max() / np.abs(ref).max()
                worst = max(worst, err)
    return worst


@pytest.fixture(scope="module", params=VEHICLES)
def model(request):
    return build_controller_model(load_vehicle(REPO / "models" / request.param))


@pytest.fixture(scope="module")
def built():
    """discrete_model per (model, hold), built once for the module's tests."""
    cache = {}

    def get(model, hold: Hold, dt: float):
        key = (id(model), hold, dt)
        if key not in cache:
            spec = PhaseSpec(dt=dt, hold=hold, discretisation=Method.EXACT)
            cache[key] = (model, discrete_model(model, spec))
        return cache[key][1]

    return get


def test_the_shipped_vehicles_are_all_here():
    assert {"han2025_uuv.yaml", "bluerov2_heavy.yaml", "bluerov2.yaml"} <= set(VEHICLES)


@pytest.mark.parametrize(("hold", "dt"), CASES)
def test_every_shipped_vehicle_matches_scipy_to_1e_12(model, built, hold, dt):
    fn = built(model, hold, dt)
    states = _states(model, np.random.default_rng(7), 1.0, 6)
    assert _worst(model, fn, dt, hold, states) < 1e-12


def test_the_split_takes_the_lag_as_constant_and_the_body_as_scheduled(model):
    x, current = ca.SX.sym("x", model.n_states), ca.SX.sym("c", 3)
    a, b = model.a_matrix(x, current), model.b_matrix(x)
    split = split_states(a, b, ca.vertcat(x, current))
    assert split.body == tuple(range(model.control.state.size))
    assert split.const == tuple(range(model.control.state.size, model.n_states))


def test_stable_and_spectrally_exact_outside_the_range(model, built):
    """At 3x the range the eigenvalues of A are still exp(lambda dt) (to 1e-9), so a stable
    continuous model gives a stable discrete one: nothing grows that should not."""
    dt, hold = 0.25, Hold.FOH
    fn = built(model, hold, dt)
    for p, current in _states(model, np.random.default_rng(3), 3.0, 4):
        a_d = np.asarray(fn(p, current)[0])
        lam = np.linalg.eigvals(np.asarray(model.a_matrix(p, current)))
        want = np.sort(np.abs(np.exp(lam * dt)))
        assert np.abs(np.sort(np.abs(np.linalg.eigvals(a_d))) - want).max() < 1e-9


@pytest.mark.parametrize(("hold", "dt"), CASES)
def test_a_stiff_100_rad_s_lag_stays_accurate(hold, dt):
    """The paper vehicle with issue 34's RexROV2 lag (first order, 0.01 s): at 0.25 s the
    former 8-substep RK4 gave the lag an eigenvalue of 53.7 (unstable); here the whole
    (A, B0, B1) is scipy's to 1e-12 and the lag's eigenvalue exp(-100 dt)."""
    vehicle = load_vehicle(REPO / "models" / "han2025_uuv.yaml")
    lag = RpmLag(time_constant_s=0.01)
    vehicle = dataclasses.replace(
        vehicle, thrusters=dataclasses.replace(vehicle.thrusters, lag=lag)
    )
    model = build_controller_model(vehicle)
    fn = discrete_model(model, PhaseSpec(dt=dt, hold=hold, discretisation=Method.EXACT))
    states = list(_states(model, np.random.default_rng(11), 1.0, 6))
    assert _worst(model, fn, dt, hold, states) < 1e-12
    z = -100 * 0.25 / 8
    assert abs((1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24) ** 8) == pytest.approx(53.67, abs=0.01)
    body = model.control.state.size
    a_lag = np.asarray(fn(*states[0])[0])[body:, body:]
    assert np.abs(np.linalg.eigvals(a_lag)).max() == pytest.approx(math.exp(-100 * dt), rel=1e-9)


def test_squarings_follow_the_bound():
    """The least q with bound dt 2^-q <= THETA."""
    assert squarings(0.0, 0.25) == 0
    assert squarings(4 * THETA, 0.25) == 0
    assert squarings(4.1 * THETA, 0.25) == 1
    assert squarings(40 * THETA, 0.25) == 4  # 10 / 2^4 <= 1 < 10 / 2^3
    with pytest.raises(ValueError, match="finite bound"):
        squarings(math.inf, 0.1)


def test_the_lag_chains_are_the_connected_components():
    """`_chains` (the squarings' independent blocks of exp(K s)) against scipy's connected
    components of the same pattern, on a random pattern of disjoint chains, shuffled."""
    rng = np.random.default_rng(5)
    sizes = [4, 4, 1, 3, 4, 2]
    pattern = scipy.linalg.block_diag(*[np.triu(np.ones((s, s))) for s in sizes]) > 0
    order = rng.permutation(pattern.shape[0])
    pattern = pattern[np.ix_(order, order)]
    _, labels = connected_components(pattern, directed=False)
    want = sorted(sorted(np.nonzero(labels == label)[0].tolist()) for label in set(labels))
    assert sorted(_chains(pattern)) == want
    assert sorted(len(c) for c in _chains(pattern)) == sorted(sizes)


def test_the_squarings_take_one_kernel_per_kind_of_lag_chain():
    """The BlueROV2 Heavy's second-order lag on each of its six inputs: six chains of one
    pattern, so one chain kernel (not one the size of the whole coupling F), called per
    chain and squaring; its Cortex-M7 text is what issue 34 measures, here its shape."""
    vehicle = load_vehicle(REPO / "models" / "bluerov2_heavy.yaml")
    model = build_controller_model(vehicle)
    fn = discrete_model(model, PhaseSpec(dt=0.25, hold=Hold.FOH, discretisation=Method.EXACT))
    source = ca.CodeGenerator("probe.c")
    source.add(fn)
    kernels = set(re.findall(r"/\* (expm_\w+):", source.dump()))
    assert {k for k in kernels if k.startswith("expm_square")} == {"expm_square_chain0"}
