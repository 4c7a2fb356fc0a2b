"""One input rule everywhere (`signature.admissible`: finite and within +-INPUT_LIMIT): the
PID baseline, `MpcController` (CasADi and compiled C solvers) and the exported C step called
through ctypes refuse every input that breaks it and answer with a safe command."""

from __future__ import annotations

import ctypes
import dataclasses
import math

import numpy as np
import pytest

from uuv_casadi.codegen.compiled import compiled_solver
from uuv_casadi.codegen.export import example_inputs
from uuv_casadi.controller.interface import Measurement, Reference
from uuv_casadi.controller.mpc import MpcController
from uuv_casadi.controller.pid import PidBaseline
from uuv_casadi.formulation.phase import Phase, QpSolver
from uuv_casadi.formulation.signature import (
    INPUT_LIMIT,
    STEP_INPUTS,
    STEP_OUTPUTS,
    StepInputs,
    StepStatus,
    admissible,
    call_step,
)
from uuv_casadi.formulation.solvers import RESIDUAL_TOLERANCE, PhaseSolver, build_phase_solvers
from uuv_casadi.model.layout import PAPER_CONTROL
from uuv_casadi.model.thrusters import thrust_allocation
from uuv_casadi.scenario import load_scenario

from .conftest import PAPER

#: The paper scenario's PID (its stated gains, configs/paper_docking.yaml).
PAPER_PID = load_scenario(PAPER).settings.controllers.pid

CONTROLLER, POSE = PAPER_CONTROL.state, PAPER_CONTROL.outputs

BAD = (
    math.nan, math.inf, -math.inf, 1e300, -1e300, 10 * INPUT_LIMIT, -10 * INPUT_LIMIT,
)  # fmt: skip
JUST_BEYOND = float(np.nextafter(INPUT_LIMIT, math.inf))


def test_admissible_is_finite_and_within_the_limit():
    assert admissible(np.zeros(3), INPUT_LIMIT, -INPUT_LIMIT, np.zeros((5, 0)), [[1.0, -2.0]])
    assert admissible()
    for bad in (*BAD, JUST_BEYOND, -JUST_BEYOND):
        assert not admissible(np.zeros(3), np.array([[0.0, bad]])), bad
        assert not admissible(bad), bad


def _entries(size: int) -> list[int]:
    """First, middle and last entry of an array of `size` entries."""
    return sorted({0, size // 2, size - 1})


# -- PID ---------------------------------------------------------------------------------


def _pid_case():
    pid = PidBaseline(PAPER_PID, PAPER_CONTROL)
    state = np.zeros(CONTROLLER.size)
    state[CONTROLLER["z"]] = 6.0
    target = np.array([[2.0], [-1.0], [7.0], [0.05], [0.3]])
    return pid, Measurement(state), Reference(target, np.array([20.0]), 0.3)


@pytest.mark.parametrize("value", BAD)
def test_pid_refuses_a_bad_pose_or_target_and_holds_its_last_command(value):
    """Every pose entry the PID reads and every target entry: a failed step that holds the
    last good command and leaves the loops as they were."""
    fields = [("pose", i) for i in CONTROLLER.index(PAPER_CONTROL.outputs.names)] + [
        ("target", i) for i in range(POSE.size)
    ]
    for field, index in fields:
        pid, measurement, reference = _pid_case()
        good = pid.step(measurement, reference)
        assert good.ok and np.all(np.isfinite(good.tau_end)) and np.any(good.tau_end != 0)
        loops = pid.pid.state()
        if field == "pose":
            state = measurement.state.copy()
            state[index] = value
            bad = pid.step(Measurement(state), reference)
        else:
            target = reference.pose.copy()
            target[index, 0] = value
            bad = pid.step(measurement, dataclasses.replace(reference, pose=target))
        context = (field, index, value)
        assert not bad.ok and bad.residual == math.inf and pid.failures == 1, context
        assert np.array_equal(bad.tau_start, good.tau_end), context
        assert np.array_equal(bad.tau_end, good.tau_end), context
        after = pid.pid.state()
        assert np.array_equal(after[0], loops[0]) and np.array_equal(after[1], loops[1]), context


def test_pid_accepts_the_limit_itself():
    pid, measurement, reference = _pid_case()
    target = reference.pose.copy()
    target[POSE["x"], 0] = INPUT_LIMIT
    out = pid.step(measurement, dataclasses.replace(reference, pose=target))
    assert out.ok and np.all(np.isfinite(out.tau_end)) and pid.failures == 0


# -- MpcController -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def compiled(qp_solvers) -> dict[Phase, PhaseSolver]:
    """Each phase's step compiled to C (the generated step, glue and checks included), from
    the session's build cache (compiled once for every module that uses it)."""
    return {phase: compiled_solver(solver) for phase, solver in qp_solvers.items()}


def _good_step(solver: PhaseSolver) -> StepInputs:
    return example_inputs(solver, 3)[1]


def _mpc_case(solvers, scenario):
    """(a controller after one good step, that step's measurement, its reference)."""
    step = _good_step(solvers[Phase.LONG])
    x = np.asarray(step.x, dtype=float)
    measurement = Measurement(x[: CONTROLLER.size], x[CONTROLLER.size :], step.current)
    reference = Reference(step.ref, np.ravel(step.depth_limit), float(step.psi_ms))
    controller = MpcController(solvers, scenario.vehicle.thrusters.lag, Phase.LONG)
    first = controller.step(measurement, reference)
    assert first.ok, first.residual
    return controller, measurement, reference


def _corrupt(measurement: Measurement, reference: Reference, field: str, index: int, value):
    if field in ("state", "lag", "current"):
        array = np.array(getattr(measurement, field), dtype=float)
        array[index] = value
        return dataclasses.replace(measurement, **{field: array}), reference
    if field == "psi_ms":
        return measurement, dataclasses.replace(reference, psi_ms=value)
    array = np.array(getattr(reference, field), dtype=float)
    array.flat[index] = value
    return measurement, dataclasses.replace(reference, **{field: array})


def _mpc_fields(measurement: Measurement, reference: Reference) -> list[tuple[str, int]]:
    fields = [("state", i) for i in range(CONTROLLER.size)]
    fields += [("lag", i) for i in _entries(measurement.lag.size)]
    fields += [("current", i) for i in range(3)]
    fields += [("pose", i) for i in _entries(reference.pose.size)]
    fields += [("depth_limit", i) for i in _entries(reference.depth_limit.size)]
    return [*fields, ("psi_ms", 0)]


def _assert_safe(command, scenario, context) -> None:
    pinv = thrust_allocation(scenario.vehicle)
    limit = scenario.vehicle.thrusters.max_thrust_N + RESIDUAL_TOLERANCE
    for tau in (command.tau_start, command.tau_end):
        assert np.all(np.isfinite(tau)), context
        assert np.abs(pinv @ tau).max() <= limit, context


@pytest.mark.slow
@pytest.mark.parametrize("where", ["casadi", "c"])
@pytest.mark.parametrize("value", BAD)
def test_mpc_refuses_every_bad_input_with_a_safe_command(
    scenario, qp_solvers, compiled, where, value
):
    """Every measurement field (state, lag, current) and reference field (pose, depth
    limit, psi_ms): refused before any solve (`rejected_inputs`), a failed step whose
    command is finite and within the thrust limits."""
    solvers = qp_solvers if where == "casadi" else compiled
    _, measurement, reference = _mpc_case(solvers, scenario)
    for field, index in _mpc_fields(measurement, reference):
        controller, measurement, reference = _mpc_case(solvers, scenario)
        bad = controller.step(*_corrupt(measurement, reference, field, index, value))
        context = (where, field, index, value)
        assert not bad.ok and controller.rejected_inputs == 1, context
        assert controller.failures == 1, context
        _assert_safe(bad, scenario, context)


@pytest.mark.slow
def test_mpc_on_compiled_c_falls_back_on_a_non_finite_answer(scenario, qp_solvers, compiled):
    """An admissible but absurd velocity (1e11 m/s) is solved, and the C step answers
    NOT_FINITE (casadi.external raises): the controller falls back like the CasADi one."""
    for solvers in (qp_solvers, compiled):
        controller, measurement, reference = _mpc_case(solvers, scenario)
        bad = controller.step(*_corrupt(measurement, reference, "state", 0, 1e11))
        assert not bad.ok and controller.rejected_inputs == 0 and controller.failures == 1
        _assert_safe(bad, scenario, solvers[Phase.LONG].execution)


# -- the exported C step, through ctypes -------------------------------------------------


class CStep:
    """The compiled step called as C calls it (CasADi's convention), so its status is read:
    work arrays sized by the library's ``<symbol>_work``, outputs pre-filled with a marker
    so an output the step leaves unwritten shows."""

    MARK = 12345.0

    def __init__(self, solver: PhaseSolver) -> None:
        lib = ctypes.CDLL(str(solver.library))
        self.function = getattr(lib, solver.symbol)
        self.function.restype = ctypes.c_int
        sizes = [ctypes.c_longlong() for _ in range(4)]
        work = getattr(lib, f"{solver.symbol}_work")
        assert work(*(ctypes.byref(s) for s in sizes)) == 0
        sz_arg, sz_res, sz_iw, sz_w = (s.value for s in sizes)
        self.arg = (ctypes.c_void_p * sz_arg)()
        self.res = (ctypes.c_void_p * sz_res)()
        self.iw = (ctypes.c_longlong * max(1, sz_iw))()
        self.w = (ctypes.c_double * max(1, sz_w))()
        fn = solver.function
        self.shapes_in = [fn.size_in(i) for i in range(fn.n_in())]
        self.shapes_out = [fn.size_out(i) for i in range(fn.n_out())]

    def __call__(self, inputs: StepInputs, null: tuple[str, ...] = ()):
        """(status, outputs by name); inputs named in `null` are passed as NULL."""
        values = [
            np.asfortranarray(np.asarray(v, dtype=float).reshape(shape, order="F"))
            for v, shape in zip(inputs.values(), self.shapes_in, strict=True)
        ]
        outputs = [np.full(shape, self.MARK, order="F") for shape in self.shapes_out]
        for i, (name, value) in enumerate(zip(STEP_INPUTS, values, strict=True)):
            self.arg[i] = None if name in null else value.ctypes.data
        for i, value in enumerate(outputs):
            self.res[i] = value.ctypes.data
        status = self.function(self.arg, self.res, self.iw, self.w, 0)
        return status, dict(zip(STEP_OUTPUTS, outputs, strict=True))


#: The exported steps tested: the paper's two phases (DAQP glue) and a 5-step qrqp phase
#: (CasADi's whole step as the solve).
EXPORTED = ("long", "short", "qrqp")


@pytest.fixture(scope="module")
def exported(scenario, qp_solvers, compiled, tmp_path_factory):
    """Per `EXPORTED` name: (the in-process solver, its compiled step through ctypes)."""
    steps = {p.value: (qp_solvers[p], CStep(compiled[p])) for p in compiled}
    spec = dataclasses.replace(
        scenario.mpc.phases[Phase.SHORT], horizon=5, moves=2, constraint_stride=1,
        solver=QpSolver.QRQP,
    )  # fmt: skip
    mpc = dataclasses.replace(scenario.mpc, phases={Phase.SHORT: spec})
    tiny = build_phase_solvers(scenario.vehicle, mpc)[Phase.SHORT]
    root = tmp_path_factory.mktemp("qrqp")
    return {**steps, "qrqp": (tiny, CStep(compiled_solver(tiny, root=root)))}


def _with(inputs: StepInputs, name: str, index: int, value: float) -> StepInputs:
    array = np.array(getattr(inputs, name), dtype=float, copy=True)
    array.flat[index] = value
    return dataclasses.replace(inputs, **{name: array})


def _assert_refused(status: int, out: dict[str, np.ndarray], expected: int, context) -> None:
    """The status, and outputs safe to apply by mistake: du = 0 (the command held), d = 0,
    residual +inf, y_pred and slack NaN."""
    assert status == expected, (status, context)
    assert np.all(out["du"] == 0) and np.all(out["d"] == 0), context
    assert out["residual"].item() == math.inf, context
    assert np.all(np.isnan(out["y_pred"])) and np.all(np.isnan(out["slack"])), context


@pytest.mark.slow
@pytest.mark.parametrize("name", EXPORTED)
def test_exported_step_solves_good_input_like_casadi(exported, name):
    """The harness itself: status 0 and CasADi's outputs; a NULL input is zeros."""
    solver, step = exported[name]
    good = _good_step(solver)
    status, out = step(good)
    want = call_step(solver.function, good)
    assert status == StepStatus.SOLVED and out["residual"].item() <= RESIDUAL_TOLERANCE
    for name in STEP_OUTPUTS:
        np.testing.assert_allclose(out[name], getattr(want, name), rtol=1e-9, atol=1e-9)
    zeros = dataclasses.replace(good, d_prev=np.zeros_like(good.d_prev))
    assert step(good, null=("d_prev",))[0] == step(zeros)[0] == StepStatus.SOLVED
    np.testing.assert_array_equal(step(good, null=("d_prev",))[1]["du"], step(zeros)[1]["du"])


@pytest.mark.slow
@pytest.mark.parametrize("name", EXPORTED)
@pytest.mark.parametrize("value", BAD)
def test_exported_step_refuses_every_bad_input_entry(exported, name, value):
    """First, middle and last entry of every input: INPUT_REFUSED, safe outputs."""
    solver, step = exported[name]
    good = _good_step(solver)
    for field in STEP_INPUTS:
        for index in _entries(np.size(getattr(good, field))):
            status, out = step(_with(good, field, index, value))
            _assert_refused(status, out, StepStatus.INPUT_REFUSED, (name, field, index, value))


@pytest.mark.slow
@pytest.mark.parametrize("name", EXPORTED)
def test_exported_step_limit_is_input_limit_exactly(exported, name):
    """INPUT_LIMIT / 10 and INPUT_LIMIT itself in one reference entry are not refused by
    the input check (the solve may still fail: then NOT_FINITE, or status 0 with a residual
    the caller checks); the next double beyond the limit is."""
    solver, step = exported[name]
    good = _good_step(solver)
    for value in (INPUT_LIMIT / 10, INPUT_LIMIT, -INPUT_LIMIT):
        status, out = step(_with(good, "ref", 0, value))
        assert status in (StepStatus.SOLVED, StepStatus.NOT_FINITE), (value, status)
        if status == StepStatus.SOLVED:
            assert np.all(np.isfinite(out["du"])) and math.isfinite(out["residual"].item())
        else:
            _assert_refused(status, out, StepStatus.NOT_FINITE, value)
    for value in (JUST_BEYOND, -JUST_BEYOND):
        status, out = step(_with(good, "ref", 0, value))
        _assert_refused(status, out, StepStatus.INPUT_REFUSED, value)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["long", "short"])
def test_exported_step_flags_a_non_finite_answer(exported, name):
    """An admissible but absurd velocity or current (1e11 m/s) overflows the 60-step
    prediction: CasADi's answer is not finite (residual +inf); the C step returns
    NOT_FINITE with safe outputs instead (the check is the glue's, shared by qrqp steps,
    whose 5-step test phase does not overflow)."""
    solver, step = exported[name]
    good = _good_step(solver)
    for field in ("x", "current"):
        bad = _with(good, field, 0, 1e11)
        assert call_step(solver.function, bad).residual.item() == math.inf, field
        status, out = step(bad)
        _assert_refused(status, out, StepStatus.NOT_FINITE, (name, field))
