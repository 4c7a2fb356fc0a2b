"""The controller runtime in the export (``OUT/controller/``) and the SIL program built from it.

``codegen/templates/controller/`` holds the hand-written runtime (`uuv_controller.c/.h`,
a port of `MpcController`) and `uuv_sil.c` (the runtime as its own process, speaking the
frame protocol of `controller.sil`). Written here per scenario: `uuv_controller_config.h`
(sizes, the phases' step headers, the SIL frames' offsets), `uuv_controller_types.h` (the
hold codes, status flags and the measurement, reference and command structs, rendered from
`abi.runtime_structs`) and `uuv_controller_config.c` (the phases' periods, holds,
horizons, the lag discretisation and the command rule's configuration, from the values
`MpcController` uses: `phase_lags`, `ThrustLimits`, `MAX_CONSECUTIVE_FAILURES`), and a
Makefile
(``codegen/templates/controller_Makefile.in``) that builds the runtime library, `uuv_sil`,
and a sanitizer build of it from ``../<phase>`` and ``../daqp``.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np

from uuv_casadi.codegen import entries
from uuv_casadi.codegen.abi import RuntimeSizes, reconfigure_frame, runtime_structs, sil_frames
from uuv_casadi.codegen.cache import content_key, file_sha256
from uuv_casadi.codegen.compiled import solver_key
from uuv_casadi.codegen.compiler import CodegenError, compiler_name, find_compiler
from uuv_casadi.codegen.daqp_source import DAQP_SDIST_SHA256
from uuv_casadi.codegen.entries import CacheRoot, ShippedEntry
from uuv_casadi.codegen.example import make
from uuv_casadi.codegen.export import export_solvers
from uuv_casadi.codegen.generate import (
    WorkSizes,
    render,
    step_work_sizes,
    template_files,
    templates_dir,
    uses_daqp_glue,
)
from uuv_casadi.formulation.command_rule import MAX_CONSECUTIVE_FAILURES, ThrustLimits, phase_lags
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.formulation.signature import INPUT_LIMIT
from uuv_casadi.formulation.solvers import PhaseSolver
from uuv_casadi.model.params import VehicleParams

RUNTIME_FILES = ("uuv_controller.h", "uuv_controller.c", "uuv_link.h", "uuv_link.c", "uuv_sil.c")
#: DAQP's files the step links (api.c, bnb.c and daqp_prox.c are never called).
DAQP_LINKED = ("auxiliary.c", "daqp.c", "factorization.c", "utils.c")
SIL_PROGRAM = "uuv_sil"
SIL_SYMBOL = "sil"  # the program's cache folder: sil-<sil_key>
PROGRAM_PATH = f"controller/{SIL_PROGRAM}"  # inside that folder
_MAKE_VARIABLES = ("CFLAGS", "LDFLAGS", "AR")  # the export's Makefile takes them from the env


def _c_array(values) -> str:
    return "{" + ", ".join(f"{float(v):.17g}" for v in np.ravel(values, order="F")) + "}"


def _max_horizon_and_slack(solvers: dict[Phase, PhaseSolver]) -> tuple[int, int]:
    """The build's largest horizon and soft-constraint count (at least 1: C arrays)."""
    max_h = max(s.spec.horizon for s in solvers.values())
    max_s = max(1, max(len(s.problem.soft_families) for s in solvers.values()))
    return max_h, max_s


def _sizes(solvers: dict[Phase, PhaseSolver]) -> RuntimeSizes:
    """The vehicle's sizes at the boundary (every phase was formulated for one vehicle)."""
    controls = {s.problem.control for s in solvers.values()}
    if len(controls) != 1:
        raise ValueError("the phases were formulated for different controlled DOFs")
    return RuntimeSizes.of(controls.pop())


def _types_header(solvers: dict[Phase, PhaseSolver]) -> str:
    """uuv_controller_types.h: the runtime's hold codes, status flags and public structs
    (`abi.runtime_structs`, the field list the SIL frames are laid out from)."""
    structs = runtime_structs(*_max_horizon_and_slack(solvers), _sizes(solvers))
    return (
        "/* The controller runtime's public types for the exported scenario's sizes (written\n"
        " * by `uuv-casadi codegen` from uuv_casadi/codegen/abi.py; included by\n"
        " * uuv_controller.h). */\n"
        "#ifndef UUV_CONTROLLER_TYPES_H\n#define UUV_CONTROLLER_TYPES_H\n\n"
        f"{structs.c_types()}\n\n#endif\n"
    )


def _config_header(
    solvers: dict[Phase, PhaseSolver],
    with_lag: bool,
    frame_order: tuple[int, ...] | None = None,
) -> str:
    """uuv_controller_config.h: the sizes, the phases' step headers and the input rule's
    limit, UUV_INPUT_LIMIT (`INPUT_LIMIT` exactly: repr keeps every digit and a '.' or
    exponent, so C reads it as the same double)."""
    work = WorkSizes.largest(step_work_sizes(s) for s in solvers.values())
    includes = "\n".join(f'#include "{s.symbol}.h"' for s in solvers.values())
    max_h, max_s = _max_horizon_and_slack(solvers)
    max_m = max(s.spec.moves for s in solvers.values())
    sizes = _sizes(solvers)
    defines = {
        "UUV_N_PHASES": len(solvers),
        "UUV_N_MEASURED": sizes.n_measured,
        "UUV_N_LAG": sizes.n_lag,
        "UUV_N_STATE": sizes.n_measured + (sizes.n_lag if with_lag else 0),
        "UUV_N_INPUTS": sizes.n_inputs,
        "UUV_N_OUTPUTS": sizes.n_outputs,
        "UUV_N_THRUSTERS": ThrustLimits.of(solvers).allocation_pinv.shape[0],
        "UUV_MAX_HORIZON": max_h,
        "UUV_MAX_MOVES": max_m,
        "UUV_MAX_SLACK": max_s,
        "UUV_SZ_ARG": work.arg,
        "UUV_SZ_RES": work.res,
        "UUV_SZ_IW": work.iw,
        "UUV_SZ_W": work.w,
        "UUV_INPUT_LIMIT": repr(float(INPUT_LIMIT)),
    }
    phases = "\n".join(f"#define UUV_PHASE_{phase.name} {i}" for i, phase in enumerate(solvers))
    lines = "\n".join(f"#define {k} {v}" for k, v in defines.items())
    return (
        "/* Sizes and phases of the exported scenario (written by `uuv-casadi codegen`). */\n"
        "#ifndef UUV_CONTROLLER_CONFIG_H\n#define UUV_CONTROLLER_CONFIG_H\n\n"
        f"{includes}\n\n{lines}\n{phases}\n\n"
        "/* The SIL frames' value offsets (uuv_casadi/codegen/abi.py, as controller/sil.py\n"
        " * packs them). */\n"
        f"{sil_frames(max_h, max_s, len(solvers), sizes, frame_order).c_defines()}\n"
        f"{reconfigure_frame(defines['UUV_N_THRUSTERS'], sizes.n_inputs).c_defines()}\n\n#endif\n"
    )


def _config_source(
    solvers: dict[Phase, PhaseSolver], vehicle: VehicleParams, with_lag: bool
) -> str:
    """uuv_controller_config.c: `uuv_controller_default_config`, written from the values
    `MpcController` runs with (its lags, thrust limits and failure rule)."""
    lag = vehicle.thrusters.lag
    lags = phase_lags(lag if with_lag else None, solvers)
    limits = ThrustLimits.of(solvers)
    pinv = limits.allocation_pinv
    body = []
    for i, (phase, solver) in enumerate(solvers.items()):
        spec, d = solver.spec, lags[phase]
        body.append(
            f"    {{\n"
            f"        uuv_phase_config* p = &config->phases[{i}];\n"
            f"        static const double a[4] = {_c_array(d.a.T)};\n"
            f"        static const double b0[2] = {_c_array(d.b0)}, b1[2] = {_c_array(d.b1)};\n"
            f'        p->name = "{phase.value}";\n'
            f"        p->dt = {spec.dt:.17g};\n"
            f"        p->hold = UUV_{spec.hold.name};\n"
            f"        p->horizon = {spec.horizon};\n"
            f"        p->moves = {spec.moves};\n"
            f"        p->n_slack = {len(solver.problem.soft_families)};\n"
            f"        p->disturbance_gain = {spec.disturbance_gain:.17g};\n"
            f"        memcpy(p->lag_a, a, sizeof(a));\n"
            f"        memcpy(p->lag_b0, b0, sizeof(b0));\n"
            f"        memcpy(p->lag_b1, b1, sizeof(b1));\n"
            f"        p->step = {solver.symbol};\n"
            f"        p->warm_start = {int(uses_daqp_glue(solver))};\n"
            f"        p->allocate = {solver.symbol}_allocate;\n"
            f"    }}"
        )
    channel = "one channel [tau, tau_dot]"
    if with_lag and lag.order == 1:
        channel = (
            f"first order, time constant {lag.time_constant_s:.17g} s: one channel [tau, unused]"
            "\n * (no input drives the second state and tau does not see it)"
        )
    return (
        "/* The exported scenario's controller configuration (written by `uuv-casadi codegen`;\n"
        f" * lag: {channel} discretised exactly per phase). */\n"
        '#include <string.h>\n\n#include "uuv_controller.h"\n\n'
        "void uuv_controller_default_config(uuv_controller_config* config) {\n"
        f"    static const double pinv[{pinv.size}] = {_c_array(pinv)};\n"
        f"    static const double lower[{limits.lower.size}] = {_c_array(limits.lower)};\n"
        f"    static const double upper[{limits.upper.size}] = {_c_array(limits.upper)};\n"
        "    memset(config, 0, sizeof(*config));\n" + "\n".join(body) + "\n"
        f"    config->initial_phase = {list(solvers).index(Phase.LONG)};\n"
        f"    config->with_lag = {int(with_lag)};\n"
        f"    config->lag_dc_gain = {lag.dc_gain if with_lag else 1.0:.17g};\n"
        f"    config->residual_tolerance = {limits.tolerance:.17g};\n"
        f"    config->max_consecutive_failures = {MAX_CONSECUTIVE_FAILURES};\n"
        "    memcpy(config->thrust_lower, lower, sizeof(lower));\n"
        "    memcpy(config->thrust_upper, upper, sizeof(upper));\n"
        "    memcpy(config->allocation_pinv, pinv, sizeof(pinv));\n"
        "}\n"
    )


def write_controller(
    out: Path,
    solvers: dict[Phase, PhaseSolver],
    vehicle: VehicleParams,
    with_lag: bool,
    frame_order: tuple[int, ...] | None = None,
) -> Path:
    """Write ``out/controller/`` (next to the phase folders and ``out/daqp``); `frame_order`
    permutes the SIL frames' fields (`abi.sil_frames`; a test's, never a user's)."""
    folder = out / "controller"
    folder.mkdir(parents=True, exist_ok=True)
    for name in RUNTIME_FILES:
        shutil.copy(templates_dir() / "controller" / name, folder / name)
    header = _config_header(solvers, with_lag, frame_order)
    (folder / "uuv_controller_config.h").write_text(header)
    (folder / "uuv_controller_types.h").write_text(_types_header(solvers))
    (folder / "uuv_controller_config.c").write_text(_config_source(solvers, vehicle, with_lag))
    daqp = " ".join(DAQP_LINKED)
    phases = " ".join(p.value for p in solvers)
    makefile = render("controller_Makefile.in", {"phases": phases, "daqp": daqp})
    (folder / "Makefile").write_text(makefile)
    return folder


def sil_key(
    solvers: dict[Phase, PhaseSolver],
    vehicle: VehicleParams,
    with_lag: bool,
    frame_order: tuple[int, ...] | None = None,
) -> str:
    """The content key of the `uuv_sil` program of these solvers, computed without writing
    the export: each phase's spec and expression graph, the runtime's generated
    configuration, every template, the generator's own source, DAQP's pinned sdist, the
    compiler's name, the build variables the Makefile reads and (`content_key`) the
    machine: a shipped program is found with no compiler and no DAQP source there."""
    templates = templates_dir()
    return content_key(
        sorted((phase.value, repr(s.spec), solver_key(s)) for phase, s in solvers.items()),
        _config_header(solvers, with_lag, frame_order),
        _types_header(solvers),
        _config_source(solvers, vehicle, with_lag),
        [(str(p), file_sha256(templates / p)) for p in template_files()],
        sorted((p.name, file_sha256(p)) for p in Path(__file__).parent.glob("*.py")),
        DAQP_SDIST_SHA256,
        compiler_name(),
        [os.environ.get(name, "") for name in _MAKE_VARIABLES],
    )  # fmt: skip


def sil_program(
    solvers: dict[Phase, PhaseSolver],
    vehicle: VehicleParams,
    with_lag: bool,
    config: str,
    with_sources: bool = False,
    frame_order: tuple[int, ...] | None = None,
) -> Path:
    """The `uuv_sil` program of these solvers, built once per `sil_key` into the build
    cache (phases, DAQP's sources and the runtime, exactly as `uuv-casadi codegen` writes
    them; `config` names the scenario in the export's comments). The folder's signed
    manifest covers every file of the build: a program or source changed since is rebuilt,
    never run. A program shipped to this machine has no export beside it;
    `with_sources` rebuilds such a folder whole."""
    cache = CacheRoot.open()
    key = sil_key(solvers, vehicle, with_lag, frame_order)
    folder = cache.entry(entries.entry_name(SIL_SYMBOL, key))
    program = folder / PROGRAM_PATH
    if _verified_program(folder, key, with_sources):
        return program
    find_compiler()  # a clear error before anything is written
    staging = cache.staging(SIL_SYMBOL)  # one per concurrent build
    try:
        export_solvers(solvers, staging, config, {phase: "sil" for phase in solvers})
        make(write_controller(staging, solvers, vehicle, with_lag, frame_order), SIL_PROGRAM)
        entries.write_manifest(staging, SIL_SYMBOL, key, entries.tree_sha256(staging))
        # replaces an incomplete or changed one (a dead install, `make clean`, an edit)
        cache.publish(staging, folder, lambda: _verified_program(folder, key, with_sources))
    finally:
        cache.remove(staging)
    return program


def _verified_program(folder: Path, key: str, with_sources: bool) -> bool:
    """True if the folder's signed manifest verifies and lists the program (and, with
    `with_sources`, the export's Makefile)."""
    files = entries.verified_files(folder, SIL_SYMBOL, key)
    needed = {PROGRAM_PATH} | ({"controller/Makefile"} if with_sources else set())
    return files is not None and needed <= set(files)


def shipped_sil_program(program: Path) -> ShippedEntry:
    """The verified `uuv_sil` at `program` (a cache folder's) as a shipment entry."""
    folder = program.parents[1]
    _, key = entries.split_entry_name(folder.name)
    files = entries.verified_files(folder, SIL_SYMBOL, key)
    if files is None or PROGRAM_PATH not in files:
        raise CodegenError(f"the SIL build {folder} does not verify; delete it to rebuild it")
    data = program.read_bytes()
    entry = ShippedEntry({SIL_PROGRAM: data}, {SIL_PROGRAM: files[PROGRAM_PATH]})
    entries.check_shipped(folder.name, entry.files, entry.sha256, (SIL_PROGRAM,))
    return entry


def install_sil_program(name: str, entry: ShippedEntry, root: Path | None = None) -> Path:
    """Put a shipped `uuv_sil` (cache folder `name`'s program, checked against the hash
    the parent recorded) into this process's build cache, atomically, unless a verified
    one is there; returns its path. A failed install leaves nothing behind."""
    cache = CacheRoot.open(root)
    folder = cache.entry(name)
    symbol, key = entries.split_entry_name(name)
    if symbol != SIL_SYMBOL or not isinstance(entry, ShippedEntry):
        raise CodegenError(f"not a SIL program's cache entry: {name!r}")
    entries.check_shipped(name, entry.files, entry.sha256, (SIL_PROGRAM,))
    if set(entry.files) != {SIL_PROGRAM}:
        raise CodegenError(f"the shipped SIL entry {name!r} holds more than {SIL_PROGRAM}")
    if _verified_program(folder, key, with_sources=False):
        return folder / PROGRAM_PATH
    staging = cache.staging(SIL_SYMBOL)
    try:
        target = staging / PROGRAM_PATH
        target.parent.mkdir()
        target.write_bytes(entry.files[SIL_PROGRAM])
        target.chmod(0o755)
        entries.write_manifest(staging, SIL_SYMBOL, key, {PROGRAM_PATH: entry.sha256[SIL_PROGRAM]})
        cache.publish(staging, folder, lambda: _verified_program(folder, key, False))
    except OSError as exc:
        raise CodegenError(f"cannot write the build cache {folder} ({exc})") from None
    finally:
        cache.remove(staging)
    return folder / PROGRAM_PATH
