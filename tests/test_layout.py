"""Named state layouts and the controller contract's data: checked by name, not by index."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from uuv_casadi.controller.interface import (
    NO_DEPTH_LIMIT_M,
    Controller,
    ControllerKind,
    Measurement,
    Reference,
    StepSpec,
)
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.solvers import Execution
from uuv_casadi.model.layout import (
    ETA,
    NAVIGATION,
    PAPER_CONTROL,
    RIGID_BODY,
    ControlLayout,
    plant_layout,
)
from uuv_casadi.simulation.registry import build_controller, registered_kinds

PAPER_STATE = ("u", "v", "w", "q", "r", "x", "y", "z", "theta", "psi")  # docs/paper.md §2


def _named(layout) -> np.ndarray:
    """A vector whose entries are their names' positions in RIGID_BODY (to read back)."""
    return np.array([RIGID_BODY[name] for name in layout.names], dtype=float)


def test_every_layout_picks_the_paper_controller_state_by_name():
    paper = PAPER_CONTROL
    assert paper.state.names == PAPER_STATE
    assert paper.outputs.names == ("x", "y", "z", "theta", "psi")
    assert paper.input_names == ("tau_u", "tau_v", "tau_w", "tau_q", "tau_r")
    for layout in (RIGID_BODY, NAVIGATION, plant_layout(6)):
        picked = [layout.names[i] for i in layout.index(paper.state.names)]
        assert tuple(picked) == PAPER_STATE
    assert tuple(RIGID_BODY.names[i] for i in paper.in_rigid_body) == PAPER_STATE
    assert tuple(NAVIGATION.names[i] for i in paper.in_navigation) == PAPER_STATE
    assert paper.controller(True).size == 20 and paper.controller(False).size == 10


def test_control_layouts_follow_the_dofs():
    """Six DOFs: the full [nu; eta] in order; roll controlled with pitch passive but
    predicted: pitch is a state and an output, not an input."""
    full = ControlLayout.from_names(("surge", "sway", "heave", "roll", "pitch", "yaw"))
    assert full.state.names == RIGID_BODY.names and full.n_inputs == 6
    assert full.outputs.names == ETA.names and full.controller(True).size == 24
    six = ControlLayout.from_names(("surge", "sway", "heave", "roll", "yaw"), ("pitch",))
    assert six.outputs.names == ETA.names and six.input_names[3] == "tau_p"
    assert six.passive_predicted == (4,) and six.passive == (4,)
    assert "pitch predicted" in six.describe()
    assert PAPER_CONTROL.describe().endswith("roll held at zero")
    for bad, match in [((0, 1, 2), "the docking needs yaw"), ((0, 0, 1, 2, 5), "distinct")]:
        with pytest.raises(ValueError, match=match):
            ControlLayout(bad[:3] if match == "distinct" else bad, bad)
    with pytest.raises(ValueError, match="unknown DOF 'rol'"):
        ControlLayout.from_names(("surge", "rol"))
    eta = PAPER_CONTROL.eta_of(np.arange(10.0))
    np.testing.assert_array_equal(eta, [5, 6, 7, 0, 8, 9])


def test_navigation_and_plant_share_the_rigid_body_names():
    plant = plant_layout(6)
    nav = _named(NAVIGATION)
    np.testing.assert_array_equal(nav[NAVIGATION.eta], _named(RIGID_BODY)[RIGID_BODY.eta])
    assert plant.names[: RIGID_BODY.size] == RIGID_BODY.names
    assert plant.names[-1] == "rpm_dot_6"


def test_bad_lookups_name_the_layout():
    with pytest.raises(KeyError, match="'roll' is not in the layout"):
        _ = ETA["roll"]
    with pytest.raises(ValueError, match="not contiguous"):
        RIGID_BODY.span(("x", "psi"))


def test_measurement_views_come_from_navigation_by_name():
    nav = _named(NAVIGATION)
    m = Measurement.from_navigation(nav, PAPER_CONTROL)
    np.testing.assert_array_equal(m.state, [RIGID_BODY[n] for n in PAPER_STATE])
    eta = PAPER_CONTROL.eta_of(m.state)
    assert eta[ETA["phi"]] == 0.0 and eta[ETA["theta"]] == RIGID_BODY["theta"]
    assert eta[ETA["psi"]] == RIGID_BODY["psi"]


@given(
    psi_now=st.floats(-50.0, 50.0),
    psi_ref=st.lists(st.floats(-50.0, 50.0), min_size=1, max_size=8),
)
def test_reference_headings_are_unwrapped_near_the_vehicle(psi_now, psi_ref):
    n = len(psi_ref)
    pose = np.zeros((5, n))
    pose[4] = psi_ref
    limit = np.full(n, np.inf)
    ref = Reference.around(pose, limit, psi_now)
    turns = (ref.pose[4] - np.asarray(psi_ref)) / (2 * math.pi)
    np.testing.assert_allclose(turns, np.round(turns), atol=1e-9)
    assert np.all(np.abs(ref.pose[4] - psi_now) <= math.pi + 1e-9)
    assert ref.psi_ms == ref.pose[4, 0]
    assert np.all(ref.depth_limit == NO_DEPTH_LIMIT_M)
    assert np.all(pose[4] == psi_ref)  # the caller's array is not modified


def test_every_controller_kind_is_registered_and_keeps_the_contract(scenario):
    assert registered_kinds() == frozenset(ControllerKind)
    for kind in (ControllerKind.PID, ControllerKind.QLPV_MPC):
        controller = build_controller(scenario, kind, Execution.CASADI)
        assert isinstance(controller, Controller)
        assert isinstance(controller.next_spec, StepSpec) and controller.failures == 0
        controller.set_phase(Phase.SHORT)
        assert isinstance(controller.next_spec, StepSpec)
    with pytest.raises(ValueError):
        build_controller(scenario, "lqr")
