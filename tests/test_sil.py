"""The C controller runtime against `MpcController`, on bad input, under sanitizers and
valgrind, and as a separate process in the loop (software-in-the-loop). The sanitizer
tests come last: their build compiles in the background from the start (`builds`)."""

from __future__ import annotations

import csv
import dataclasses
import json
import shutil
import struct
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from uuv_casadi.codegen.abi import SIL_VERSION, RuntimeSizes, RuntimeStatus, sil_frames
from uuv_casadi.codegen.controller_export import sil_key, sil_program
from uuv_casadi.codegen.example import make
from uuv_casadi.controller.interface import (
    ControllerKind,
    ControllerLost,
    Measurement,
    Reference,
)
from uuv_casadi.controller.mpc import MpcController
from uuv_casadi.controller.sil import (
    ECHO,
    HELLO,
    MAGIC_REQUEST,
    MAGIC_RESPONSE,
    SHUTDOWN,
    STEP,
    SilController,
)
from uuv_casadi.formulation.command_rule import MAX_CONSECUTIVE_FAILURES, ThrustLimits
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.signature import INPUT_LIMIT
from uuv_casadi.formulation.solvers import RESIDUAL_TOLERANCE
from uuv_casadi.model.layout import PAPER_CONTROL
from uuv_casadi.model.thrusters import thrust_allocation
from uuv_casadi.simulation.mission_loop import run_mission
from uuv_casadi.simulation.registry import build_controller

from .conftest import PAPER, kill_after

PAPER_SIZES = RuntimeSizes.of(PAPER_CONTROL)

pytestmark = pytest.mark.slow
REL = 1e-9
BAD = (np.nan, np.inf, -np.inf, 1e300, -1e300, 10 * INPUT_LIMIT, -10 * INPUT_LIMIT)


@pytest.fixture(scope="module")
def builds(scenario, qp_solvers):
    """The paper's `uuv_sil` (the build cache's, its export beside it) and its sanitizer
    build (`make sanitize`: one compiler process for a minute or two), started in the
    background as soon as the program exists, so it compiles on the second core while the
    tests before the sanitizer section (at the end of this file) run; those wait for it."""
    vehicle, with_lag = scenario.vehicle, scenario.mpc.with_lag
    program = sil_program(qp_solvers, vehicle, with_lag, str(PAPER), with_sources=True)
    with ThreadPoolExecutor(1) as pool:
        yield program, pool.submit(make, program.parent, "sanitize")


@pytest.fixture(scope="module")
def program(builds) -> Path:
    return builds[0]


def sil(program: Path, **kwargs) -> SilController:
    return SilController(program, (Phase.LONG, Phase.SHORT), **kwargs)


def corrupt(steps, where: dict[int, tuple[str, int, float]]):
    """The steps with one value replaced at the given indices: (field, entry, value)."""
    out = []
    for k, (phase, m, r) in enumerate(steps):
        if k in where:
            field, entry, value = where[k]
            if field == "state":
                state = m.state.copy()
                state[entry] = value
                m = dataclasses.replace(m, state=state)
            else:
                pose = r.pose.copy()
                pose.flat[entry] = value
                r = dataclasses.replace(r, pose=pose)
        out.append((phase, m, r))
    return out


def fly(controller, steps):
    commands = []
    for phase, m, r in steps:
        controller.set_phase(phase)
        commands.append(controller.step(m, r))
    return commands


def in_process(scenario, qp_solvers_c, **kwargs) -> MpcController:
    return MpcController(qp_solvers_c, scenario.vehicle.thrusters.lag, **kwargs)


@pytest.fixture(scope="module")
def compiled(scenario):
    return build_controller(scenario, ControllerKind.QLPV_MPC).solvers


def assert_same_commands(ours, theirs):
    assert len(ours) == len(theirs)
    for k, (a, b) in enumerate(zip(ours, theirs, strict=True)):
        assert a.ok == b.ok and a.phase == b.phase and a.dt == b.dt, k
        for name in ("tau_start", "tau_end"):
            x, y = getattr(a, name), getattr(b, name)
            assert np.all(np.abs(x - y) <= REL * np.maximum(1.0, np.abs(y))), (k, name, x, y)


def test_runtime_equals_mpc_controller_across_a_swap_and_failures(
    scenario, program, recorded, compiled
):
    """Recorded closed-loop inputs with a NaN measurement (not solved), an absurd one
    (the QP refuses it) and a NaN reference injected: commands equal to 1e-9 throughout."""
    swap = next(k for k, (p, _, _) in enumerate(recorded) if p is Phase.SHORT)
    steps = corrupt(
        recorded,
        {40: ("state", 0, np.nan), swap - 2: ("state", 7, 1e300), swap + 15: ("pose", 3, np.nan)},
    )
    python = fly(in_process(scenario, compiled), steps)
    controller = sil(program)
    try:
        c = fly(controller, steps)
    finally:
        controller.close()
    assert_same_commands(c, python)
    # a corrupted measurement is also the next step's x_prev: that step fails too
    failed = [40, 41, swap - 2, swap - 1, swap + 15]
    assert [k for k, cmd in enumerate(c) if not cmd.ok] == failed
    assert controller.failures == len(failed)


def test_bad_input_never_becomes_thrust(scenario, program, recorded):
    """NaN, +-inf, +-1e300 and +-10 INPUT_LIMIT in every measurement field and in every
    reference entry: a non-OK command that is finite and within the thrust limits, every
    time."""
    pinv = thrust_allocation(scenario.vehicle)
    limit = scenario.vehicle.thrusters.max_thrust_N + RESIDUAL_TOLERANCE
    _, m0, r0 = recorded[5]
    controller = sil(program)
    cases = 0
    try:
        fly(controller, recorded[:5])
        for value in BAD:
            fields = [("state", i) for i in range(m0.state.size)]
            fields += [("lag", i) for i in range(10)] + [("current", i) for i in range(3)]
            fields += [("pose", i) for i in range(r0.pose.size)]
            fields += [("depth", i) for i in range(r0.depth_limit.size)] + [("psi", 0)]
            for field, i in fields:
                m, r = m0, r0
                if field in ("state", "lag", "current"):
                    base = {"state": m0.state, "lag": np.zeros(10), "current": np.zeros(3)}
                    array = np.array(getattr(m0, field) if getattr(m0, field) is not None
                                     else base[field], dtype=float)  # fmt: skip
                    array[i] = value
                    m = dataclasses.replace(m0, **{field: array})
                elif field == "pose":
                    pose = r0.pose.copy()
                    pose.flat[i] = value
                    r = dataclasses.replace(r0, pose=pose)
                elif field == "depth":
                    depth = r0.depth_limit.copy()
                    depth[i] = value
                    r = dataclasses.replace(r0, depth_limit=depth)
                else:
                    r = dataclasses.replace(r0, psi_ms=value)
                cmd = controller.step(m, r)
                cases += 1
                assert not cmd.ok, (field, i, value)
                for tau in (cmd.tau_start, cmd.tau_end):
                    assert np.all(np.isfinite(tau)), (field, i, value)
                    assert np.abs(pinv @ tau).max() <= limit, (field, i, value)
                # good input solves again at once, or one step later (a corrupted state is
                # the next step's x_prev)
                assert controller.step(m0, r0).ok or controller.step(m0, r0).ok
    finally:
        controller.close()
    assert cases > 2500


def test_zero_force_after_the_configured_failures(program, recorded):
    controller = sil(program, max_consecutive_failures=3)
    _, m, r = recorded[5]
    bad = dataclasses.replace(m, state=np.full(m.state.size, np.nan))
    try:
        fly(controller, recorded[:5])
        commands = [controller.step(bad, r) for _ in range(4)]
    finally:
        controller.close()
    assert np.any(commands[1].tau_end != 0)  # 2 failures: the plan's next moves
    assert np.all(commands[2].tau_end == 0) and np.all(commands[3].tau_end == 0)


def test_the_command_rule_is_the_same_in_python_and_c(scenario, program, recorded, compiled):
    """`max_consecutive_failures` = 2 in both controllers, over recorded inputs with runs of
    failed steps (refused states, which also fail the next step as its x_prev, and NaN
    references, which fail one step) in both phases and right after the swap: the same
    commands step by step, zero force exactly from each run's second failure until a
    solve succeeds, and the same counts of failures, zeroed and clamped steps. The C
    runtime's default is written from Python's."""
    config = (program.parent / "uuv_controller_config.c").read_text()
    assert f"config->max_consecutive_failures = {MAX_CONSECUTIVE_FAILURES};" in config
    swap = next(k for k, (p, _, _) in enumerate(recorded) if p is Phase.SHORT)
    nan_state, nan_pose = ("state", 0, np.nan), ("pose", 3, np.nan)
    where = {10: nan_state, 20: nan_state, 21: ("state", 7, 1e300), 40: nan_pose,
             45: nan_pose, 46: nan_pose, swap + 1: nan_pose, swap + 2: nan_state}  # fmt: skip
    steps = corrupt(recorded[: swap + 20], where)
    python = in_process(scenario, compiled, max_consecutive_failures=2)
    ours = fly(python, steps)
    controller = sil(program, max_consecutive_failures=2)
    try:
        theirs = fly(controller, steps)
    finally:
        controller.close()
    assert_same_commands(theirs, ours)
    failed = [k for k, cmd in enumerate(ours) if not cmd.ok]
    assert failed == [10, 11, 20, 21, 22, 40, 45, 46, swap + 1, swap + 2, swap + 3], failed
    run, zeroed = 0, []
    for k, cmd in enumerate(ours):
        run = 0 if cmd.ok else run + 1
        if run >= 2:
            zeroed.append(k)
            assert np.all(cmd.tau_end == 0) and np.all(theirs[k].tau_end == 0), k
        elif not cmd.ok:
            assert np.any(cmd.tau_end != 0), k  # the first failure: the plan's next move
    assert zeroed == [11, 21, 22, 46, swap + 2, swap + 3]
    assert (python.failures, python.zeroed, python.clamped) == (len(failed), len(zeroed), 0)
    assert (controller.failures, controller.zeroed, controller.clamped) == (
        python.failures,
        python.zeroed,
        python.clamped,
    )


def test_thrust_limits_scale_back_like_the_runtime(scenario, qp_solvers):
    """`ThrustLimits.within` (the runtime's within_thrust_limits, the formulation's limits):
    within limit + tolerance unchanged; beyond it scaled until the worst force is exactly at
    its limit, the others inside theirs; NaN thruster forces count as within, an infinite
    one zeroes the command."""
    limits = ThrustLimits.of(qp_solvers)
    m = scenario.vehicle.thrusters.max_thrust_N
    assert np.all(limits.upper == m) and np.all(limits.lower == -m)
    pinv = thrust_allocation(scenario.vehicle)
    np.testing.assert_array_equal(limits.allocation_pinv, pinv)
    tau = np.array([1.0, 0.5, -0.2, 0.1, 0.3])
    peak = np.abs(pinv @ tau).max()
    inside = tau * (m + 0.5 * limits.tolerance) / peak
    same, clamped = limits.within(inside)
    assert same is inside and not clamped
    for sign in (1.0, -1.0):
        scaled, clamped = limits.within(3.0 * sign * inside)
        thrust = pinv @ scaled
        assert clamped and np.abs(thrust).max() == pytest.approx(m, rel=1e-15)
        assert np.all(limits.lower <= thrust + 1e-9) and np.all(thrust <= limits.upper + 1e-9)
    nan = np.full(5, np.nan)
    assert limits.within(nan)[0] is nan and not limits.within(nan)[1]
    zero, clamped = limits.within(np.array([np.inf, 0.0, 0.0, 0.0, 0.0]))
    assert clamped and np.all(zero == 0)


def test_a_killed_controller_ends_the_run_as_controller_lost(scenario, program):
    controller = sil(program, timeout_s=2.0)
    result = run_mission(
        scenario, controller, ControllerKind.SIL, on_progress=kill_after(controller, 10.0)
    )
    controller.close()
    assert result.failure_cause == "controller_lost" and not result.success
    assert "uuv_sil" in result.error and 9.5 < result.rows[-1]["t"] <= 10.5


def test_a_hung_controller_is_lost_within_its_timeout():
    hang = (sys.executable, "-c", "import sys, time; sys.stdin.buffer.read(16); time.sleep(60)")
    with pytest.raises(ControllerLost, match=r"no answer within 0\.5 s"):
        SilController(Path("uuv_sil"), (Phase.LONG,), runner=hang, timeout_s=0.5)


def test_sil_run_equals_the_in_process_run(tmp_path):
    """`uuv-casadi run --controller sil` and `--controller qlpv_mpc` on the paper scenario:
    the same metrics and timeseries to 1e-6 (wall-clock columns aside)."""
    runs = {}
    for kind in ("qlpv_mpc", "sil"):
        out = tmp_path / kind
        proc = subprocess.run(
            [sys.executable, "-m", "uuv_casadi.cli", "run", str(PAPER), "--controller", kind,
             "--out", str(out), "--quiet"],
            capture_output=True, text=True, check=False,
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        runs[kind] = out
    a, b = (json.loads((runs[k] / "metrics.json").read_text()) for k in ("qlpv_mpc", "sil"))
    assert a["success"] and b["success"] and a["docking_time_s"] == b["docking_time_s"]
    for key in ("terminal_error", "overshoot", "convergence_time_s"):
        for name, value in a[key].items():
            assert b[key][name] == pytest.approx(value, rel=1e-6, abs=1e-9), (key, name)
    assert b["round_trip_ms"]["median"] > 0
    rows = [list(csv.DictReader((runs[k] / "timeseries.csv").open())) for k in runs]
    assert len(rows[0]) == len(rows[1]) > 1000
    for ra, rb in zip(*rows, strict=True):
        for col, text in ra.items():
            if col == "solve_ms":  # wall-clock time
                continue
            try:
                x, y = float(text), float(rb[col])
            except ValueError:
                assert text == rb[col], col
                continue
            assert abs(x - y) <= 1e-6 * max(1.0, abs(x)) or (np.isnan(x) and np.isnan(y)), col


def test_the_aarch64_build_under_qemu_gives_the_same_commands(program, recorded):
    """The runtime cross-compiled for aarch64 Linux (static) and run by qemu-aarch64 through
    the same protocol: its commands equal the host build's to 1e-9 over the phase swap."""
    for tool in ("aarch64-linux-gnu-gcc", "qemu-aarch64"):
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} not installed")
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    from sil_aarch64 import aarch64_program

    cross = aarch64_program(program)
    assert cross.read_bytes()[18:20] == (183).to_bytes(2, "little")  # EM_AARCH64
    steps = recorded[:140]  # the swap is at step 115
    host = sil(program)
    arm = sil(cross, runner=("qemu-aarch64",), timeout_s=30.0)
    try:
        assert_same_commands(fly(arm, steps), fly(host, steps))
    finally:
        host.close()
        arm.close()


def test_the_program_is_found_by_its_key_without_a_compiler(
    program, scenario, qp_solvers, monkeypatch
):
    """A built program is found again from the solvers alone, whatever config path names
    it and with no compiler on PATH (what a Dask worker without one relies on); another
    horizon is another program."""
    monkeypatch.setenv("PATH", "")
    again = sil_program(qp_solvers, scenario.vehicle, scenario.mpc.with_lag, "elsewhere.yaml")
    assert again == program
    with_lag = scenario.mpc.with_lag
    assert sil_key(qp_solvers, scenario.vehicle, not with_lag) != sil_key(
        qp_solvers, scenario.vehicle, with_lag
    )
    longer = dataclasses.replace(scenario.mpc.phases[Phase.SHORT], horizon=61)
    other = {**qp_solvers, Phase.SHORT: dataclasses.replace(qp_solvers[Phase.SHORT], spec=longer)}
    assert sil_key(other, scenario.vehicle, with_lag) != sil_key(
        qp_solvers, scenario.vehicle, with_lag
    )


def test_sanitizers_and_valgrind_are_clean(builds, recorded, tmp_path):
    """The runtime built with -fsanitize=address,undefined, and the normal build under
    valgrind, on recorded and corrupted inputs: no report, clean exit. (The valgrind run
    comes first, while the sanitizer build may still be compiling.)"""
    program, asan_build = builds
    steps = corrupt(recorded[:80], {10: ("state", 2, np.nan), 30: ("pose", 7, 1e300)})
    valgrind = shutil.which("valgrind") is not None
    if valgrind:
        vg_log = tmp_path / "valgrind.log"
        runner = ("valgrind", "--error-exitcode=9", "--leak-check=full", "-q")
        controller = sil(program, runner=runner, log=vg_log, timeout_s=60.0)
        fly(controller, steps[:30])
        controller.close()
    asan_build.result()
    log = tmp_path / "asan.log"
    asan = sil(program.parent / "uuv_sil_asan", log=log, timeout_s=30.0)
    fly(asan, steps)
    asan.close()
    assert asan._proc.returncode == 0, log.read_text()[-2000:]
    text = log.read_text()
    assert "ERROR: AddressSanitizer" not in text and "runtime error" not in text, text[-2000:]
    if not valgrind:
        pytest.skip("valgrind not installed")
    assert controller._proc.returncode == 0, vg_log.read_text()[-2000:]


# -- raw frames against the sanitizer build --------------------------------------------

REJECTED, BAD_ARGUMENT = RuntimeStatus.REJECTED, RuntimeStatus.BAD_ARGUMENT
RESPONSE = struct.Struct("<IHHIi")


def frame(kind: int, seq: int = 1, arg: int = 0, values=None) -> bytes:
    """A request frame (header, then the values as little-endian float64)."""
    head = struct.pack("<IHHII", MAGIC_REQUEST, SIL_VERSION, kind, seq, arg)
    return head + (b"" if values is None else np.asarray(values, "<f8").tobytes())


def step_request(m: Measurement, r: Reference, max_horizon: int) -> tuple[int, np.ndarray]:
    """(arg, values) of a STEP request for phase 0, laid out by `abi.sil_frames`."""
    layout = sil_frames(max_horizon, 1, 2, PAPER_SIZES).request
    values = np.zeros(layout.size)
    field = layout.unpack(values)
    n = r.pose.shape[1]
    field["horizon"][0] = n
    field["state"][:] = m.state
    field["lag"][:] = 0.0 if m.lag is None else m.lag
    field["current"][:] = 0.0 if m.current is None else m.current
    field["psi_ms"][0] = r.psi_ms
    field["pose"][: 5 * n] = np.ravel(r.pose, order="F")
    field["depth_limit"][:n] = r.depth_limit
    return (m.lag is not None) | (m.current is not None) << 1, values


def run_frames(program: Path, stream: bytes) -> subprocess.CompletedProcess:
    """`program` on `stream` as its whole stdin, within 20 s; no sanitizer report."""
    proc = subprocess.run([str(program)], input=stream, capture_output=True, timeout=20)
    text = proc.stderr.decode(errors="replace")
    assert "Sanitizer" not in text and "runtime error" not in text, text[-2000:]
    assert proc.returncode in (0, 3), (proc.returncode, text[-2000:])
    if proc.returncode == 3:  # a bad frame: one line that says so
        assert text.startswith("uuv_sil: ") and text.count("\n") == 1, text
    return proc


def responses(stdout: bytes, max_horizon: int, max_slack: int):
    """The well-formed responses in `stdout`: (kind, seq, status, values) each."""
    layout = sil_frames(max_horizon, max_slack, 2, PAPER_SIZES).response
    size = RESPONSE.size + 8 * layout.size
    assert len(stdout) % size == 0, len(stdout)
    out = []
    for start in range(0, len(stdout), size):
        magic, version, kind, seq, status = RESPONSE.unpack_from(stdout, start)
        assert (magic, version) == (MAGIC_RESPONSE, SIL_VERSION)
        values = np.frombuffer(stdout, "<f8", layout.size, start + RESPONSE.size)
        out.append((kind, seq, status, layout.unpack(values)))
    return out


@pytest.fixture(scope="module")
def asan(builds) -> tuple[Path, int, int]:
    """uuv_sil_asan, and its build's maximum horizon and slack count (from HELLO)."""
    program, asan_build = builds
    asan_build.result()
    path = program.parent / "uuv_sil_asan"
    controller = sil(path, timeout_s=30.0)
    controller.close()
    return path, controller.max_horizon, controller.max_slack


def test_well_formed_requests_with_bad_values_get_a_non_zero_status(asan, recorded):
    """One sanitizer process, well-formed STEP requests: horizon 0, -1, H+1, NaN, 1.5, inf,
    -1e300; phase bits out of range; all-NaN, all-inf, all -1e300 and random-bit payloads.
    Each gets a well-formed answer with a non-zero status (refused or a bad argument) and a
    finite command; a pose at INPUT_LIMIT is not refused, the next double beyond it is; the
    process answers a good request after them all and shuts down cleanly."""
    program, h, s = asan
    _, m, r = recorded[5]
    arg, good = step_request(m, r, h)
    bad = []
    layout = sil_frames(h, s, 2, PAPER_SIZES).request
    for horizon in (0, -1, h + 1, np.nan, 1.5, np.inf, -1e300):
        values = good.copy()
        values[layout.offset("horizon")] = horizon
        bad.append((arg, values))
    bad += [(arg | phase << 8, good) for phase in (2, 255)] + [(0xFFFFFFFF, good)]
    bad += [(arg, np.full(good.size, x)) for x in (np.nan, np.inf, -1e300)]
    rng = np.random.default_rng(0)
    bad += [(arg, rng.integers(0, 2**64, good.size, np.uint64).view("<f8")) for _ in range(5)]
    at_limit, beyond = good.copy(), good.copy()
    pose_x = layout.offset("pose")  # x at step 1
    at_limit[pose_x], beyond[pose_x] = INPUT_LIMIT, np.nextafter(INPUT_LIMIT, np.inf)
    requests = [(arg, good), (arg, at_limit), (arg, beyond), *bad, (arg, good)]
    stream = b"".join(frame(STEP, k, a, v) for k, (a, v) in enumerate(requests))
    proc = run_frames(program, stream + frame(SHUTDOWN, 999))
    assert proc.returncode == 0
    answers = responses(proc.stdout, h, s)
    expected = [(STEP, k) for k in range(len(requests))] + [(SHUTDOWN, 999)]
    assert [(kind, seq) for kind, seq, _, _ in answers] == expected
    status = [st for _, _, st, _ in answers[:-1]]
    assert status[0] == 0 and answers[0][3]["ok"][0] == 1  # solved and applied
    assert not status[1] & REJECTED and status[2] & REJECTED, status[:3]
    assert all(st & (REJECTED | BAD_ARGUMENT) for st in status[3:-1]), status
    for _, _, _, values in answers[:-1]:
        assert np.all(np.isfinite(values["tau_start"])) and np.all(np.isfinite(values["tau_end"]))


def test_truncated_or_foreign_frames_end_the_process_cleanly(asan):
    """A frame cut short is end of input (exit 0, the answers so far complete); a wrong
    magic, version or kind after a good HELLO exits 3 with one stderr line."""
    program, h, s = asan
    hello = frame(HELLO)
    step = frame(STEP, 2, 0, np.zeros(sil_frames(h, s, 2, PAPER_SIZES).request.size))
    cut = [hello[:n] for n in (1, 8, 15)] + [step[:n] for n in (16, 24, len(step) - 1)]
    for stream, answered in [(b"", 0), *((c, 0) for c in cut), (hello + step[:40], 1)]:
        proc = run_frames(program, stream)
        assert proc.returncode == 0 and len(responses(proc.stdout, h, s)) == answered, stream
    foreign = [frame(kind) for kind in (0, ECHO + 1, 0xFFFF)]
    other = (SIL_VERSION + 1).to_bytes(2, "little")  # a foreign protocol version
    for offset, field in ((0, b"UUVR"), (0, bytes(4)), (4, other), (4, bytes(2))):
        foreign.append(hello[:offset] + field + hello[offset + len(field) :])
    for stream in foreign:
        proc = run_frames(program, hello + stream + hello)
        assert proc.returncode == 3 and len(responses(proc.stdout, h, s)) == 1, stream


def test_random_streams_never_crash_the_sanitizer_build(asan, recorded):
    """300 seeded streams: random bytes, or good frames with random bytes changed, some cut
    short: each ends with exit 0 or 3 (`run_frames`) and only well-formed answers."""
    program, h, s = asan
    _, m, r = recorded[5]
    arg, good = step_request(m, r, h)
    frames = [frame(HELLO), frame(STEP, 7, arg, good), frame(SHUTDOWN)]
    rng = np.random.default_rng(1)
    for _ in range(300):
        flavour = rng.integers(3)
        if flavour == 0:
            stream = rng.bytes(rng.integers(0, 400))
        else:
            data = bytearray(b"".join(frames[k] for k in rng.integers(0, 3, rng.integers(1, 4))))
            for at in rng.integers(0, len(data), rng.integers(1, 4)):
                data[at] = rng.integers(256)
            stream = bytes(data[: rng.integers(0, len(data) + 1)] if flavour == 2 else data)
        responses(run_frames(program, stream).stdout, h, s)
