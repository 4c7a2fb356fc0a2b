"""Re-allocation after a thruster failure (`reconfigure`): the QP's planned thrusts keep the
failed unit at zero and the others within their limits, and the in-process controller,
the C runtime in its own process (SIL) and on the emulated board (PIL) command the same
forces after it.

The flight: the paper scenario's first 8 s with T1 (one of the coaxial mains: T2 can take
the whole surge force alone, at half the authority) stopped at 5 s and the controller
re-allocated over the units left at 6 s. The replays feed every controller the same
recorded measurements and references."""

from __future__ import annotations

import dataclasses
import shutil

import numpy as np
import pytest

from uuv_casadi.controller.interface import ControllerKind
from uuv_casadi.controller.mpc import MpcController
from uuv_casadi.formulation.solvers import RESIDUAL_TOLERANCE, build_phase_solvers
from uuv_casadi.mission.thruster_health import remaining_allocation
from uuv_casadi.model.thrusters import allocation_matrix, control_layout, thrust_allocation
from uuv_casadi.scenario.faults import FaultConfig, FaultKind
from uuv_casadi.simulation.mission_loop import run_mission
from uuv_casadi.simulation.registry import build_controller

pytestmark = pytest.mark.slow
FAILED = 0  # T1
RECONFIGURE_STEP = 24  # t = 6 s at the long phase's 0.25 s
DURATION_S = 8.0
PIL_TOOLS = ("arm-none-eabi-gcc", "arm-none-eabi-size", "arm-none-eabi-nm", "qemu-system-arm")


def _allocation(vehicle) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The allocation over the units left (`remaining_allocation`), the failed one [0, 0]."""
    alive = np.ones(len(vehicle.thrusters.lower_N), dtype=bool)
    alive[FAILED] = False
    lower, upper = vehicle.thrusters.lower_N.copy(), vehicle.thrusters.upper_N.copy()
    lower[FAILED] = upper[FAILED] = 0.0
    return remaining_allocation(vehicle, alive), lower, upper


class _Reconfiguring:
    """Records what the loop hands the controller, and re-allocates it before step
    `RECONFIGURE_STEP` (no `reconfigure` of its own: the mission's detector stays out)."""

    def __init__(self, inner, allocation) -> None:
        self.inner, self.allocation, self.steps, self.commands = inner, allocation, [], []
        self._phase = None

    next_spec = property(lambda self: self.inner.next_spec)
    failures = property(lambda self: self.inner.failures)
    periods = property(lambda self: self.inner.periods)
    libraries = property(lambda self: self.inner.libraries)

    def __getattr__(self, name):
        if name == "reconfigure":
            raise AttributeError(name)
        return getattr(self.inner, name)

    def set_phase(self, phase) -> None:
        self._phase = phase
        self.inner.set_phase(phase)

    def step(self, measurement, reference):
        if len(self.steps) == RECONFIGURE_STEP:
            self.inner.reconfigure(*self.allocation)
        self.steps.append((self._phase, measurement, reference))
        command = self.inner.step(measurement, reference)
        self.commands.append(command)
        return command


@pytest.fixture(scope="module")
def flight(scenario):
    """The scenario cut to 8 s with T1 stopped at 5 s, and its recorded flight (the
    compiled in-process controller, re-allocated at 6 s)."""
    simulation = dataclasses.replace(scenario.settings.simulation, duration_s=DURATION_S)
    faults = (FaultConfig(t_s=5.0, thruster="T1", kind=FaultKind.STOP),)
    settings = dataclasses.replace(scenario.settings, simulation=simulation, faults=faults)
    short = dataclasses.replace(scenario, settings=settings)
    allocation = _allocation(short.vehicle)
    recorder = _Reconfiguring(build_controller(short, ControllerKind.QLPV_MPC), allocation)
    run_mission(short, recorder, ControllerKind.QLPV_MPC)
    assert len(recorder.steps) > RECONFIGURE_STEP + 4
    return short, allocation, recorder


def replay(controller, steps, allocation, planned=None):
    """The controller's commands on the recorded steps, re-allocated before the same step;
    `planned` collects, after it, each step's planned inputs (inputs x moves)."""
    commands = []
    for k, (phase, measurement, reference) in enumerate(steps):
        if k == RECONFIGURE_STEP:
            controller.reconfigure(*allocation)
        controller.set_phase(phase)
        command = controller.step(measurement, reference)
        commands.append(command)
        if planned is not None and k >= RECONFIGURE_STEP and command.ok:
            rest = np.cumsum(controller.plan, axis=1) + command.tau_end[:, None]
            planned.append(np.column_stack([command.tau_end, rest]))
    return commands


def assert_same_forces(ours, theirs, tolerance=1e-6):
    assert len(ours) == len(theirs)
    for k, (a, b) in enumerate(zip(ours, theirs, strict=True)):
        assert a.ok == b.ok and a.phase == b.phase, k
        for name in ("tau_start", "tau_end"):
            x, y = getattr(a, name), getattr(b, name)
            np.testing.assert_allclose(x, y, rtol=tolerance, atol=tolerance, err_msg=f"{k} {name}")


@pytest.fixture(scope="module")
def python_replay(flight):
    """The in-process CasADi controller's replay and its planned inputs after the fault."""
    short, allocation, recorder = flight
    solvers = build_phase_solvers(short.vehicle, short.mpc)
    controller = MpcController(solvers, short.vehicle.thrusters.lag)
    planned: list[np.ndarray] = []
    commands = replay(controller, recorder.steps, allocation, planned)
    return commands, planned


def test_planned_thrusts_keep_the_failed_unit_at_zero_and_the_rest_within_limits(
    flight, python_replay
):
    """After the re-allocation every planned input of every step's plan puts exactly zero
    on T1 and keeps every other unit within its limits (pinv @ u, checked here); the
    nominal allocation would have given T1 thrust for the same inputs (the check bites),
    and the units left produce each planned force (B @ thrust = u)."""
    short, (pinv, lower, upper), _ = flight
    commands, planned = python_replay
    assert all(c.ok for c in commands[RECONFIGURE_STEP:])
    assert len(planned) == len(commands) - RECONFIGURE_STEP
    nominal = thrust_allocation(short.vehicle)
    layout = control_layout(short.vehicle)
    b = allocation_matrix(short.vehicle.thrusters)[list(layout.controlled)]
    b[:, FAILED] = 0.0  # the force each unit's thrust gives; T1 gives none
    t1_nominal = 0.0
    for plan in planned:
        thrust = pinv @ plan
        assert np.all(thrust[FAILED] == 0.0)
        assert np.all(thrust <= upper[:, None] + RESIDUAL_TOLERANCE)
        assert np.all(thrust >= lower[:, None] - RESIDUAL_TOLERANCE)
        np.testing.assert_allclose(b @ thrust, plan, rtol=1e-9, atol=1e-6)
        t1_nominal = max(t1_nominal, float(np.abs(nominal[FAILED] @ plan).max()))
    assert t1_nominal > 1.0  # [N]: the nominal allocation would split surge onto T1


def test_in_process_python_equals_the_compiled_controller_after_reconfigure(flight, python_replay):
    """The CasADi controller (formulated again for the new allocation) and the compiled
    steps (the allocation a runtime parameter of their QP) command the same forces."""
    _, _, recorder = flight
    assert_same_forces(python_replay[0], recorder.commands)


def test_sil_equals_python_after_reconfigure(flight, python_replay):
    """The C runtime in its own process, sent a RECONFIGURE frame at 6 s."""
    short, allocation, recorder = flight
    controller = build_controller(short, ControllerKind.SIL)
    try:
        commands = replay(controller, recorder.steps, allocation)
    finally:
        controller.close()
    assert_same_forces(commands, python_replay[0])


def test_pil_equals_python_after_reconfigure(flight, python_replay):
    """The same RECONFIGURE frame over the emulated board's UART (skipped without the
    cross tools and QEMU; CI has them)."""
    for tool in PIL_TOOLS:
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} not installed")
    short, allocation, recorder = flight
    controller = build_controller(short, ControllerKind.PIL)
    try:
        commands = replay(controller, recorder.steps, allocation)
    finally:
        controller.close()
    assert_same_forces(commands, python_replay[0])


def test_a_bad_allocation_is_refused_and_changes_nothing(flight):
    """A matrix of another shape, a NaN or crossed limits: ValueError, the limits kept."""
    short, (pinv, lower, upper), _ = flight
    controller = MpcController(
        build_phase_solvers(short.vehicle, short.mpc), short.vehicle.thrusters.lag
    )
    before = controller.thrust_limits
    bad_lower = lower.copy()
    bad_lower[1] = 1.0
    for args in ((pinv[:, :-1], lower, upper), (pinv * np.nan, lower, upper),
                 (pinv, bad_lower, upper)):  # fmt: skip
        with pytest.raises(ValueError):
            controller.reconfigure(*args)
    assert controller.thrust_limits is before
