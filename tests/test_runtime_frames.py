"""The parent checks every frame a C runtime answers (`controller.sil_contract`), with a
fake runtime: a small Python program speaking the SIL frame protocol (`FAKE`), whose
answers are laid out by `codegen.abi` and broken one field at a time. Nothing is compiled.

Each case is an escape found by fault injection: a STEP answer with ok = 1 and NaN or
1e300 thrust taken as a good step, a period of 0 or 1e300 (a mission that never ends),
NaN fields ending the run as `error`, a handshake never answered making `uuv-casadi run`
exit 1 with no files, and `uuv_sil.log` / `pil.log` opened through a planted link.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest

from uuv_casadi.cli import main
from uuv_casadi.codegen.abi import (
    HELLO_HEAD,
    HELLO_PHASE,
    HOLD_CODE,
    SIL_VERSION,
    RuntimeSizes,
    RuntimeStatus,
    sil_frames,
)
from uuv_casadi.codegen.pil_image import PilImage
from uuv_casadi.controller import pil as pil_module
from uuv_casadi.controller.interface import (
    ControllerKind,
    ControllerLost,
    LostController,
    Measurement,
    Reference,
)
from uuv_casadi.controller.sil import SilController
from uuv_casadi.controller.sil_contract import RuntimeContract, SilPhase
from uuv_casadi.errors import MISSION_FAILED
from uuv_casadi.formulation.command_rule import ThrustLimits
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.model.layout import PAPER_CONTROL
from uuv_casadi.model.thrusters import thrust_allocation
from uuv_casadi.simulation import registry
from uuv_casadi.simulation.mission_loop import run_mission

from .conftest import scenario_variant, short_paper_scenario

#: The fake runtime: answers HELLO, STEP and SHUTDOWN from the JSON beside it (argv[0] +
#: ".json"): `hello`, `steps` (a valid answer per phase index), `faults` (by STEP count:
#: values to set by offset, a status, extra or missing bytes, or silence).
FAKE = """\
import json, struct, sys, time
spec = json.load(open(sys.argv[0] + ".json"))
inp, out = sys.stdin.buffer, sys.stdout.buffer
def read(n):
    data = b""
    while len(data) < n:
        chunk = inp.read(n - len(data))
        if not chunk:
            sys.exit(0)
        data += chunk
    return data
steps = 0
while True:
    magic, version, kind, seq, arg = struct.unpack("<IHHII", read(16))
    if kind in (2, 4):
        read(8 * spec["request_values"])
    if kind == 1:
        fault, values = spec["hello_fault"], list(spec["hello"])
    elif kind == 2:
        fault, values = spec["faults"].get(str(steps), {}), list(spec["steps"][(arg >> 8) & 255])
        steps += 1
    else:
        fault, values = {}, [0.0] * spec["response_values"]
    if fault.get("silent"):
        time.sleep(60)
    for offset, value in fault.get("set", {}).items():
        values[int(offset)] = value
    frame = struct.pack("<IHHIi", 0x52565555, version, kind, seq, fault.get("status", 0))
    frame += struct.pack("<%dd" % len(values), *values) + b"\\0" * fault.get("extra", 0)
    out.write(frame[: fault.get("cut", len(frame))])
    out.flush()
    if kind == 3:
        break
"""

PHASES = (Phase.LONG, Phase.SHORT)
SIZES = RuntimeSizes.of(PAPER_CONTROL)


@pytest.fixture(scope="module")
def contract(scenario) -> RuntimeContract:
    """The paper's phases and thrust limits, stated here by hand (no solver built)."""
    specs = {
        phase: SilPhase(s.dt, s.hold, s.horizon, s.moves, n_slack)
        for (phase, s), n_slack in zip(scenario.mpc.phases.items(), (2, 4), strict=True)
    }
    pinv = thrust_allocation(scenario.vehicle)
    m = np.full(pinv.shape[0], scenario.vehicle.thrusters.max_thrust_N, dtype=float)
    limits = ThrustLimits(pinv, -m, m)
    return RuntimeContract(specs, 60, 4, SIZES, limits)


def answers(contract: RuntimeContract) -> tuple[list[float], list[list[float]]]:
    """A valid HELLO, and a valid STEP answer per phase (ok, zero force), by `abi`."""
    frames = sil_frames(contract.max_horizon, contract.max_slack, len(PHASES), SIZES)
    hello = np.zeros(frames.response.size)
    field = frames.hello.unpack(hello)
    head = {
        "version": SIL_VERSION, "max_horizon": contract.max_horizon,
        "max_slack": contract.max_slack, "n_measured": SIZES.n_measured,
        "n_inputs": SIZES.n_inputs, "n_outputs": SIZES.n_outputs, "n_phases": len(PHASES),
        "initial_phase": 0, "state_bytes": 59176, "stack_bytes": -1,
    }  # fmt: skip
    for name in HELLO_HEAD:
        field[name][0] = head[name]
    rows = field["phases"].reshape(-1, len(HELLO_PHASE))
    steps = []
    for i, phase in enumerate(PHASES):
        spec = contract.specs[phase]
        rows[i] = (spec.dt, HOLD_CODE[spec.hold], spec.horizon, spec.moves, spec.n_slack)
        step = np.zeros(frames.response.size)
        out = frames.response.unpack(step)
        for name, value in (("phase", i), ("hold", HOLD_CODE[spec.hold]), ("ok", 1),
                            ("dt", spec.dt), ("horizon", spec.horizon),
                            ("n_slack", spec.n_slack), ("qp_iterations", 3),
                            ("solve_us", 250.0)):  # fmt: skip
            out[name][0] = value
        steps.append(step.tolist())
    return hello.tolist(), steps


def offset(name: str, entry: int = 0) -> int:
    """A STEP answer's value offset (`abi.sil_frames`, the paper's build)."""
    return sil_frames(60, 4, len(PHASES), SIZES).response.offset(name) + entry


def hello_offset(name: str) -> int:
    return sil_frames(60, 4, len(PHASES), SIZES).hello.offset(name)


def fake_runtime(
    folder: Path, contract: RuntimeContract, faults: dict | None = None, hello: dict | None = None
) -> Path:
    """An executable fake `uuv_sil` in `folder` answering valid frames but for `faults` (by
    STEP count) and `hello` (the HELLO's fault)."""
    folder.mkdir(parents=True, exist_ok=True)
    program = folder / "uuv_sil"
    program.write_text(f"#!{sys.executable}\n{FAKE}")
    program.chmod(0o755)
    good_hello, steps = answers(contract)
    spec = {
        "request_values": sil_frames(60, 4, len(PHASES), SIZES).request.size,
        "response_values": len(good_hello), "hello": good_hello, "steps": steps,
        "faults": {str(k): v for k, v in (faults or {}).items()}, "hello_fault": hello or {},
    }  # fmt: skip
    Path(f"{program}.json").write_text(json.dumps(spec))
    return program


@pytest.fixture(scope="module")
def inputs(scenario) -> tuple[Measurement, Reference]:
    """A measurement and a reference of the long phase's horizon (values are not read by
    the fake: only their layout matters)."""
    horizon = scenario.mpc.phases[Phase.LONG].horizon
    pose = np.zeros((SIZES.n_outputs, horizon))
    return Measurement(np.zeros(SIZES.n_measured)), Reference(pose, np.full(horizon, 50.0), 0.0)


def fly(program: Path, contract, inputs, steps: int = 3, **kwargs) -> SilController:
    controller = SilController(program, PHASES, timeout_s=2.0, contract=contract, **kwargs)
    try:
        for _ in range(steps):
            controller.step(*inputs)
    finally:
        controller.close()
    return controller


def test_good_frames_are_taken(tmp_path, contract, inputs):
    """The fake's valid answers: commands on the phase's grid, nothing lost."""
    controller = fly(fake_runtime(tmp_path, contract), contract, inputs, steps=5)
    assert len(controller.round_trip_ms) == 5 and controller.failures == 0
    assert controller.next_spec.dt == contract.specs[Phase.LONG].dt


MAX = 600.0  # the paper's thrust limit per thruster [N]
BAD_STEPS = {
    "nan thrust": ({"set": {offset("tau_start", 0): float("nan")}}, "tau_start"),
    "absurd thrust": ({"set": {offset("tau_end", 1): 1e300}}, "tau_end"),
    "infinite thrust": ({"set": {offset("tau_end", 0): float("-inf")}}, "tau_end"),
    "thrust beyond the limits": ({"set": {offset("tau_end", 0): 10 * 4 * MAX}}, "thruster"),
    "dt 0": ({"set": {offset("dt"): 0.0}}, "dt 0.0"),
    "dt 1e300": ({"set": {offset("dt"): 1e300}}, "dt 1e+300"),
    "dt nan": ({"set": {offset("dt"): float("nan")}}, "dt nan"),
    "the other phase's dt": ({"set": {offset("dt"): 0.1}}, "dt 0.1"),
    "phase nan": ({"set": {offset("phase"): float("nan")}}, "phase nan"),
    "another phase": ({"set": {offset("phase"): 1.0}}, "phase 1"),
    "hold 7": ({"set": {offset("hold"): 7.0}}, "hold 7"),
    "horizon": ({"set": {offset("horizon"): 59.0}}, "horizon 59"),
    "slack count": ({"set": {offset("n_slack"): 1e9}}, "n_slack"),
    "ok 0.5": ({"set": {offset("ok"): 0.5}}, "ok 0.5"),
    "ok with a fallback": ({"status": int(RuntimeStatus.FALLBACK)}, "fallback"),
    "not ok without one": ({"set": {offset("ok"): 0.0}, "status": 0}, "fallback"),
    "unknown status flags": ({"status": 1 << 20}, "status"),
    "negative status": ({"status": -1}, "status -1"),
    "failures jump": ({"set": {offset("failures"): 7.0}}, "failures 7"),
    "rejected nan": ({"set": {offset("rejected"): float("nan")}}, "rejected nan"),
    "iterations 1e300": ({"set": {offset("qp_iterations"): 1e300}}, "qp_iterations"),
    "solve time nan": ({"set": {offset("solve_us"): float("nan")}}, "solve_us"),
    "negative solve time": ({"set": {offset("solve_us"): -5.0}}, "solve_us"),
    "nan prediction when ok": ({"set": {offset("y_pred", 3): float("nan")}}, "y_pred"),
    "infinite slack when ok": ({"set": {offset("slack", 1): float("inf")}}, "slack"),
    "residual above tolerance when ok": ({"set": {offset("residual"): 1.0}}, "residual"),
    "zeroed yet ok": ({"status": int(RuntimeStatus.SAFE_ZERO)}, "zeroed, yet applied"),
    "safe zero with force": (
        {
            "status": int(RuntimeStatus.SAFE_ZERO | RuntimeStatus.FALLBACK),
            "set": {offset("ok"): 0.0, offset("failures"): 1.0, offset("tau_end", 0): 1.0},
        },
        "tau_end not zero",
    ),
    "bytes after the frame": ({"extra": 8}, "more bytes"),
    "frame cut short": ({"cut": 100}, "no answer within"),
}


@pytest.mark.parametrize("case", list(BAD_STEPS))
def test_a_bad_step_answer_is_lost(case, tmp_path, contract, inputs):
    """The third STEP answer broken in one field (ok = 1 otherwise): `ControllerLost`
    naming the field, never a command."""
    fault, says = BAD_STEPS[case]
    program = fake_runtime(tmp_path, contract, {2: fault})
    controller = SilController(program, PHASES, timeout_s=1.0, contract=contract)
    try:
        controller.step(*inputs)
        controller.step(*inputs)
        with pytest.raises(ControllerLost, match="uuv_sil") as lost:
            controller.step(*inputs)
    finally:
        controller.close()
    assert says in str(lost.value), str(lost.value)
    assert len(controller.solve_ms) == 2  # the bad answer never became a command


def test_a_failed_step_may_carry_nan_predictions(tmp_path, contract, inputs):
    """ok = 0 with FALLBACK, the failure counted, NaN predictions and residual: taken."""
    nan = float("nan")
    fault = {
        "status": int(RuntimeStatus.FALLBACK | RuntimeStatus.REJECTED),
        "set": {offset("ok"): 0.0, offset("failures"): 1.0, offset("rejected"): 1.0,
                offset("residual"): nan, offset("y_pred", 0): nan},
    }  # fmt: skip
    controller = fly(fake_runtime(tmp_path, contract, {0: fault}), contract, inputs, steps=1)
    assert controller.failures == 1


BAD_HELLOS = {
    "silent": ({"silent": True}, "no answer within"),
    "nan version": ({"set": {hello_offset("version"): float("nan")}}, "version nan"),
    "foreign version": ({"set": {hello_offset("version"): SIL_VERSION + 1.0}}, "version"),
    "huge horizon": ({"set": {hello_offset("max_horizon"): 1e12}}, "max_horizon"),
    "another horizon": ({"set": {hello_offset("max_horizon"): 61.0}}, "expected (60, 4"),
    "three phases": ({"set": {hello_offset("n_phases"): 3.0}}, "3 phases"),
    "another vehicle": ({"set": {hello_offset("n_inputs"): 6.0}}, "n_inputs=6"),
    "initial phase out of range": ({"set": {hello_offset("initial_phase"): 2.0}}, "initial"),
    "a phase's dt 0": ({"set": {hello_offset("phases"): 0.0}}, "dt 0.0"),
    "a phase's other dt": ({"set": {hello_offset("phases"): 0.2}}, "phase long"),
    "a phase's hold": ({"set": {hello_offset("phases") + 1: 0.0}}, "phase long"),
    "status": ({"status": 4}, "status 4"),
    "cut": ({"cut": 40}, "no answer within"),
}


@pytest.mark.parametrize("case", list(BAD_HELLOS))
def test_a_lost_or_garbled_handshake_is_lost(case, tmp_path, contract):
    """`ControllerLost` from the constructor, the fake's process stopped."""
    fault, says = BAD_HELLOS[case]
    program = fake_runtime(tmp_path, contract, hello=fault)
    started = []
    real = SilController._exchange

    def exchange(self, *args, **kwargs):
        started.append(self._proc)
        return real(self, *args, **kwargs)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(SilController, "_exchange", exchange)
        with pytest.raises(ControllerLost, match="uuv_sil") as lost:
            SilController(program, PHASES, timeout_s=0.5, contract=contract)
    assert says in str(lost.value), str(lost.value)
    assert started[0].poll() is not None  # no process left behind


def test_a_program_that_cannot_start_is_lost(tmp_path, contract):
    """A missing or non-executable runtime: `ControllerLost`, not an `OSError`."""
    text = tmp_path / "uuv_sil"
    text.write_text("not a program")
    for program in (tmp_path / "missing", text):
        with pytest.raises(ControllerLost, match="could not start"):
            SilController(program, PHASES, contract=contract)


def test_nan_fields_end_the_mission_as_controller_lost(tmp_path, contract):
    """A mission flown with the fake, whose sixth answer has a NaN phase (the run ended
    as `error` before): `controller_lost` after 5 rows, the cause in the events."""
    scenario = short_paper_scenario()
    program = fake_runtime(tmp_path, contract, {5: {"set": {offset("phase"): float("nan")}}})
    controller = SilController(program, PHASES, timeout_s=2.0, contract=contract)
    try:
        result = run_mission(scenario, controller, ControllerKind.SIL)
    finally:
        controller.close()
    assert result.failure_cause == "controller_lost" and not result.success
    assert len(result.rows) == 5 and "phase nan" in result.error
    assert result.events[-1]["kind"] == "controller_lost"
    assert result.events[-1]["cause"] == result.error


HANDSHAKE_S = 0.5  # the fake builds' timeout [s]


@pytest.fixture
def fake_build(tmp_path, contract, monkeypatch):
    """`registry.sil_build` and the PIL image replaced by a fake runtime that never
    answers its handshake (in `tmp_path / "cache"`, where the runtime's log goes)."""
    program = fake_runtime(tmp_path / "cache", contract, hello={"silent": True})
    monkeypatch.setattr(registry, "sil_build", lambda scenario: program)
    monkeypatch.setattr(registry, "pil_image", lambda *args: PilImage(program, {}))
    monkeypatch.setattr(pil_module, "qemu_command", lambda elf, *board: (str(elf),))
    monkeypatch.setattr(pil_module, "PIL_TIMEOUT_S", HANDSHAKE_S)
    real = SilController.__init__

    def quick(self, *args, **kwargs) -> None:  # `uuv_sil`'s 5 s timeout, shortened
        real(self, *args, **{"timeout_s": HANDSHAKE_S, **kwargs})

    monkeypatch.setattr(SilController, "__init__", quick)
    return program


def _casadi_scenario(tmp_path: Path) -> Path:
    """The paper scenario, its MPC and plant in CasADi (nothing compiled), 30 s long."""

    def edit(data: dict) -> None:
        data["controllers"]["qlpv_backend"] = "casadi"
        data["simulation"]["duration_s"] = 30.0

    return scenario_variant(tmp_path, edit)


@pytest.mark.parametrize("kind", ["sil", "pil"])
def test_an_unanswered_handshake_ends_the_run_as_controller_lost(
    kind, tmp_path, fake_build, capsys
):
    """`uuv-casadi run --controller sil|pil` on a runtime that never answers its HELLO
    (exit 1, `internal error: ControllerLost`, no files before): the run's folder is
    written (timeseries, events, metrics) with `controller_lost` and its cause, and the
    exit status is a failed mission's."""
    config = _casadi_scenario(tmp_path)
    out = tmp_path / "run"
    code = main(["run", str(config), "--controller", kind, "--out", str(out), "--quiet",
                 "--no-mcap"])  # fmt: skip
    printed = capsys.readouterr()
    assert code == MISSION_FAILED, printed.err
    assert "internal error" not in printed.err and "controller_lost" in printed.out
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["failure_cause"] == "controller_lost" and not metrics["success"]
    assert "no answer within 0.5 s" in metrics["error"] and "\n" not in metrics["error"]
    events = json.loads((out / "events.json").read_text())
    assert events[-1] == {"t": 0.0, "kind": "controller_lost", "cause": metrics["error"]}
    assert (out / "timeseries.csv").read_text().startswith("t,")


def test_the_builders_stand_in_a_lost_controller(tmp_path, fake_build):
    """`build_controller` of a runtime lost at its handshake: a `LostController` on the
    configured grids, whose first step raises the loss."""
    scenario = short_paper_scenario()
    lost = registry.build_controller(scenario, ControllerKind.SIL)
    assert isinstance(lost, LostController)
    assert lost.periods == {s.dt for s in scenario.mpc.phases.values()}
    lost.set_phase(Phase.SHORT)
    assert lost.next_spec.dt == scenario.mpc.phases[Phase.SHORT].dt
    with pytest.raises(ControllerLost, match=r"no answer within 0\.5 s"):
        lost.step(None, None)


@pytest.mark.parametrize("link", ["symlink", "hardlink"])
@pytest.mark.parametrize("kind", ["sil", "pil"])
def test_the_runtime_log_is_never_written_through_a_planted_link(kind, link, tmp_path, fake_build):
    """A symbolic or hard link planted at the build's `uuv_sil.log` / `pil.log` (which
    truncated the file it points at): that file is left as it was, the log is a new file."""
    outside = tmp_path / "precious.txt"
    outside.write_text("keep me\n")
    log = fake_build.parent / f"{'uuv_sil' if kind == 'sil' else 'pil'}.log"
    (os.symlink if link == "symlink" else os.link)(outside, log)
    registry.build_controller(short_paper_scenario(), ControllerKind(kind)).close()
    assert outside.read_text() == "keep me\n"
    assert not log.is_symlink() and log.stat().st_nlink == 1
    assert not os.path.samefile(log, outside)
