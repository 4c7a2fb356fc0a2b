"""The ``uuv-casadi`` command line. User errors print one line and exit with code 2."""

from __future__ import annotations

import argparse
import errno
import json
import os
import sys
import warnings
from collections.abc import Sequence
from typing import NoReturn

from uuv_casadi import __version__
from uuv_casadi.campaign.command import add_dask_arguments, add_suite_parser, seed_arg
from uuv_casadi.campaign.command import add_parser as add_montecarlo_parser
from uuv_casadi.errors import MAX_MESSAGE_CHARS, MISSION_FAILED, UserError, one_line
from uuv_casadi.safe_files import output_folder

DESCRIPTION = (
    "Dock a UUV with a moving mother ship in simulation: fly missions with the PID, MPC, "
    "QLPV-MPC or NMPC (in process, as C in its own process, on an emulated Cortex-M7), "
    "compare controllers, replay recorded logs, export the MPC as C, benchmark it and run "
    "campaigns. Bad input prints one line and exits with code 2. "
    "`uuv-casadi COMMAND --help` describes each command and its options."
)


def _cmd_model_show(args: argparse.Namespace) -> int:
    from uuv_casadi.errors import ConfigError
    from uuv_casadi.model.authority import authority_findings
    from uuv_casadi.model.derived import summary
    from uuv_casadi.model.vehicle import load_vehicle

    def num(value: float | None) -> str:
        """Four significant digits (0.2634, 30, 1105), whole numbers from 10^4 up (14126);
        None (a speed nothing damps) is "unbounded"."""
        if value is None:
            return "unbounded"
        return f"{value:.0f}" if 1e4 <= abs(value) < 1e15 else f"{value:.4g}"

    vehicle = load_vehicle(args.file)
    for note in vehicle.notes:  # what loading changed or doubts (a symmetrised M_A, ...)
        print(f"note: {note}", file=sys.stderr)
    at_rest, _ = authority_findings(vehicle, 0.0)  # a speed every vehicle must fly
    if at_rest:
        raise ConfigError(args.file, "controlled_dofs", at_rest[0])
    info = summary(vehicle)
    if args.json:
        print(json.dumps(info, indent=2, allow_nan=False))
        return 0
    print(f"vehicle {info['name']}: W = {num(info['weight_N'])} N, "
          f"B = {num(info['buoyancy_N'])} N")  # fmt: skip
    diag = ", ".join(num(v) for v in info["mass_matrix_diag"])
    print(f"  mass matrix diagonal [kg, kg m^2]: {diag}")
    for dof, force in info["max_generalised_force"].items():
        print(f"  max {dof}: {num(force):>8}", end="")
    print("  [N, N m]")
    speeds = ", ".join(f"{k} {num(v)}" for k, v in info["max_speed"].items())
    print(f"  steady top speed at full thrust [m/s, rad/s]: {speeds}")
    print(f"  free ascent speed (net buoyancy only): {num(info['free_ascent_speed_m_s'])} m/s")
    period = info["pitch_restoring_period_s"]
    print(f"  pitch restoring period: {num(period)} s" if period else "  no pitch restoring")
    print(f"  control: {info['control']}")
    for line in info["passive"]:
        print(f"  {line}")
    lag = info["lag"]
    shape = (
        f"first order, tau = {num(lag['time_constant_s'])} s"
        if lag["order"] == 1
        else f"omega_n = {num(lag['natural_frequency_rad_s'])} rad/s, "
        f"zeta = {num(lag['damping_ratio'])}"
    )
    print(
        f"  rpm lag: {shape}, DC gain = {num(lag['dc_gain'])}, "
        f"2 % settling = {num(lag['settling_time_2pct_s'])} s (step response)"
    )
    return 0


def _cmd_model_import(args: argparse.Namespace) -> int:
    from pathlib import Path

    from uuv_casadi.model import description_import as di
    from uuv_casadi.model.description_source import parse_arg, thruster_manager_limit
    from uuv_casadi.model.vehicle import load_vehicle

    limit, limit_from = args.max_thrust, "--max-thrust"
    if args.thruster_manager is not None:  # uuv_simulator's allocation config states it
        limit = thruster_manager_limit(args.thruster_manager)
        limit_from = f"{Path(args.thruster_manager).name} thruster_manager.max_thrust"
    options = di.ImportOptions(
        args=tuple(parse_arg(a) for a in args.arg),
        package_paths=tuple(Path(p) for p in args.package_path),
        max_thrust_N=limit,
        max_thrust_source=limit_from,
        gravity_m_s2=args.gravity,
        name=args.name,
    )
    imported = di.write_vehicle_file(args.description, args.out, options)
    for line in imported.unconverted:
        print(f"note: not converted: {line}", file=sys.stderr)
    vehicle = load_vehicle(args.out)  # the written file loads, or a line naming its key
    print(f"{args.out}: vehicle {vehicle.name}, {len(vehicle.thrusters.units)} thrusters")
    return 0


def _cmd_codegen(args: argparse.Namespace) -> int:
    from pathlib import Path

    from uuv_casadi.codegen.compiled import solver_key
    from uuv_casadi.codegen.daqp_source import daqp_source
    from uuv_casadi.codegen.package import write_package
    from uuv_casadi.formulation.solvers import build_phase_solvers
    from uuv_casadi.progress import Stages
    from uuv_casadi.scenario import load_scenario

    scenario = load_scenario(args.config)
    # a bad --daqp-source is refused before any progress line (one line, nothing written)
    daqp = daqp_source(Path(args.daqp_source)) if args.daqp_source else None
    out = output_folder(args.out)
    stage = Stages("codegen")
    stage("building each phase's QP")
    solvers = build_phase_solvers(scenario.vehicle, scenario.mpc)
    keys = {phase: solver_key(solver) for phase, solver in solvers.items()}
    runtime = (scenario.vehicle, scenario.mpc.with_lag)
    target = scenario.settings.target  # the firmware's board, the export's precision
    package = write_package(
        solvers, out, args.config, keys, daqp, measure=not args.no_measure, runtime=runtime,
        progress=stage, board=target.board, precision=target.precision,
    )  # fmt: skip
    stage.done()
    for phase, exported in package.phases.items():
        mem, timing = package.memory[phase], package.timing[phase]
        timed = "" if timing is None else f", host median {timing.median_ms * 1e3:.0f} us"
        print(
            f"{exported.folder}: {solvers[phase].symbol} (work arrays {mem['work_bytes']} B"
            f"{timed}); build with `make -C {exported.folder}`"
        )
    board = target.board.spec
    print(
        f"{package.firmware}: {board.cpu} test firmware (QEMU {board.machine}, "
        f"{target.precision.value} precision, arm-none-eabi-gcc + newlib); build and run "
        f"with `make -C {package.firmware} run`"
    )
    print(f"{out / 'README.md'}: memory, timing and the build command of each target")
    _print_budget(scenario, package.measured(scenario.settings.target.board), solvers)
    return 0


def fresh_output(out: str | None, default: str, marker: str, force: bool, what: str):
    """The output folder of a command whose earlier output (`marker` in it) must not be
    overwritten silently: an explicit `out` holding one is refused unless `force`; the
    `default` folder, if taken, becomes the first free `default`-2, -3, ... (said on stderr)."""
    from pathlib import Path

    if out is not None:
        path = Path(out)
        if (path / marker).exists() and not force:
            raise UserError(
                f"--out: {path} holds an earlier {what} ({marker}); pass --force to overwrite "
                "it, or another --out"
            )
        return output_folder(path)
    path = Path(default)
    if (path / marker).exists() and not force:
        n = 2
        while (Path(f"{default}-{n}") / marker).exists():
            n += 1
        print(f"note: {path} holds an earlier {what}; writing {default}-{n}", file=sys.stderr)
        path = Path(f"{default}-{n}")
    return output_folder(path)


def _cmd_migrate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from uuv_casadi.config import read_text_file
    from uuv_casadi.migrations import FileKind
    from uuv_casadi.rewrite import migrate_file
    from uuv_casadi.safe_files import replace_file

    path = Path(args.file)
    if args.in_place and path.is_symlink():
        raise UserError(f"{path}: is a symbolic link; migrate the file it points to")
    result = migrate_file(path, FileKind(args.kind) if args.kind else None)
    for change in result.changes:
        print(f"migrated {change.key}: {change.replacement}", file=sys.stderr)
    if not result.comments_kept:
        print(f"note: {path}: written out whole; its comments are not kept", file=sys.stderr)
    if not args.in_place:
        sys.stdout.write(result.text)
        return 0
    original = read_text_file(path)
    if result.text == (original if original.endswith("\n") else original + "\n"):
        print(f"{path}: already at the current schema; unchanged")
        return 0
    backup = path.with_name(path.name + ".bak")
    try:
        replace_file(backup, original.encode("utf-8"))
        replace_file(path, result.text.encode("utf-8"))
    except OSError as exc:
        raise UserError(f"{exc.filename or path}: cannot write ({exc.strerror or exc})") from None
    print(f"{path}: migrated ({len(result.changes)} changes); the original kept as {backup}")
    return 0


def _cmd_examples(args: argparse.Namespace) -> int:
    from uuv_casadi.scenario.examples import write_examples

    out = output_folder(args.dir, "DIR")
    written = write_examples(out, force=args.force)
    print(f"wrote {len(written)} files into {out}/configs and {out}/models; try "
          f"`uuv-casadi check {out / 'configs' / 'paper_docking.yaml'}`")  # fmt: skip
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from pathlib import Path

    from uuv_casadi.bench import BACKENDS, format_table, run_bench, write_json
    from uuv_casadi.formulation.phase import QpSolver
    from uuv_casadi.scenario import load_scenario, with_qp_solver
    from uuv_casadi.scenario.examples import shipped_config

    if args.backend not in (*BACKENDS, "all"):
        raise UserError(
            f"--backend: expected one of {', '.join(BACKENDS)} or all, got {args.backend!r}"
        )
    backends = tuple(BACKENDS) if args.backend == "all" else (args.backend,)
    if args.steps is not None and args.steps < 1:
        raise UserError(f"--steps: expected a positive number of steps, got {args.steps}")
    scenario = load_scenario(args.config or shipped_config("paper_docking.yaml"))
    if args.qp_solver:
        scenario = with_qp_solver(scenario, QpSolver(args.qp_solver))
    if args.json:
        json_path = Path(args.json)
        output_folder(json_path.parent, "--json")
        if json_path.is_dir():
            raise UserError(f"--json: {json_path} is a folder; expected a file name")
    from uuv_casadi.progress import Stages

    stage = Stages("bench")
    doc = run_bench(scenario, backends, args.steps, progress=stage)
    stage.done()
    print(format_table(doc))
    for row in doc["budget"]:
        for item in row["over"]:
            print(f"warning: budget: {item}", file=sys.stderr)
    if args.json:
        write_json(doc, Path(args.json))
        print(f"wrote {args.json}")
    return 0


def _load_for_run(args: argparse.Namespace):
    from uuv_casadi.controller.interface import ControllerKind
    from uuv_casadi.scenario import load_scenario

    scenario = load_scenario(args.config)
    _print_warnings(scenario.warnings)
    names = getattr(args, "controllers", None)
    default = scenario.settings.controllers.default.value
    option = "--controllers" if names else "--controller"
    names = names.split(",") if names else [args.controller or default]
    known = [k.value for k in ControllerKind]
    for name in names:
        if name not in known:
            raise UserError(
                f"{option}: unknown controller {name!r}; expected one of {', '.join(known)}"
            )
    return scenario, [ControllerKind(name) for name in names]


def _start_ns(args: argparse.Namespace, scenario) -> int:
    """--start-time as ns since the epoch (0 without it), checked against the run's span."""
    from uuv_casadi.fieldlog.messages import start_time_ns

    if args.start_time is None:
        return 0
    return start_time_ns(args.start_time, scenario.settings.simulation.duration_s)


_START_HELP = (
    "stamp run.mcap from TIME: ISO 8601 with its zone (2026-12-25T09:30:00Z) or seconds "
    "since 1970-01-01 UTC, so the log lines up with real bags (default: 0, the simulated "
    "clock from 1970-01-01)"
)


def _cmd_run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from uuv_casadi.reporting import run_to_dir

    scenario, names = _load_for_run(args)
    seed = args.seed
    stem = Path(args.config).stem
    if args.trial is not None:
        from uuv_casadi.campaign.trials import replay_scenario

        if args.trial < 0:
            raise UserError(f"--trial: expected a trial index >= 0, got {args.trial}")
        scenario, seed = replay_scenario(scenario, args.trial, args.seed)
        stem = f"{stem}-trial{args.trial}"
    out = Path(args.out or f"runs/{stem}-{names[0].value}")  # checked as run_to_dir makes it
    start_ns = _start_ns(args, scenario)
    result, metrics = run_to_dir(
        scenario, names[0], out, seed, progress=not args.quiet, record=not args.no_mcap,
        start_ns=start_ns,
    )  # fmt: skip
    name = names[0].value
    if metrics.get("success"):
        print(f"{name}: docked at {metrics['docking_time_s']:.2f} s; wrote {out}/")
        return 0
    cause = metrics.get("failure_cause")
    simulated = metrics.get("simulated_s", 0.0)
    reason = f": {one_line(result.error, 120)}" if result.error else ""
    for e in (e for e in result.events if e.get("kind") == "capsized"):
        reason = (
            f": {e['axis']} {e['angle_deg']:.1f} deg at {e['t']:.2f} s, past {e['limit_deg']:g}"
        )
    print(f"{name}: not docked ({cause}{reason}) after {simulated:.1f} s; wrote {out}/")
    return 130 if result.interrupted else MISSION_FAILED


def _cmd_identify(args: argparse.Namespace) -> int:
    from pathlib import Path

    from uuv_casadi.identification.command import identify

    stem = Path(args.log).stem
    out = fresh_output(args.out, f"runs/{stem}-identify", "identify.json", args.force, "identify")
    record = identify(args.log, args.vehicle, out, args.params, args.topics, args.thrust_topic)
    for warning in record["warnings"]:
        print(f"warning: {warning}", file=sys.stderr)
    done = sum(p["identified"] for p in record["parameters"])
    print(f"identified {done} of {len(record['parameters'])} parameters; wrote {out}/")
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from pathlib import Path

    from uuv_casadi.fieldlog.topics import load_topic_map
    from uuv_casadi.reporting import replay_to_dir
    from uuv_casadi.scenario import load_scenario

    scenario = load_scenario(args.config)
    _print_warnings(scenario.warnings)
    log = Path(args.log)  # read as a regular file only (fieldlog.reader)
    if not log.exists():
        raise UserError(f"{log}: no such log file")
    topic_map = load_topic_map(args.topics) if args.topics else None
    out = fresh_output(args.out, f"runs/{log.stem}-replay", "replay.csv", args.force, "replay")
    kind = None
    if args.controller is not None:
        from uuv_casadi.controller.interface import ControllerKind

        known = [k.value for k in ControllerKind]
        if args.controller not in known:
            raise UserError(
                f"--controller: unknown controller {args.controller!r}; "
                f"expected one of {', '.join(known)}"
            )
        kind = ControllerKind(args.controller)
    result = replay_to_dir(log, scenario, out, topic_map, kind, progress=not args.quiet)
    for warning, count in result.warnings.items():
        print(f"warning: {warning}" + (f" ({count}x)" if count > 1 else ""), file=sys.stderr)
    counts = result.estimator
    print(
        f"replayed {len(result.rows)} decisions to t = {result.rows[-1]['t']:.2f} s: "
        f"final stage {result.final_stage}, fixes {counts['used']} used, "
        f"{counts['rejected']} rejected; wrote {out}/"
    )
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from uuv_casadi.scenario import load_scenario
    from uuv_casadi.scenario.derived_settings import derived_values
    from uuv_casadi.scenario.layers import scenario_mapping
    from uuv_casadi.scenario.plant_truth import plant_lines
    from uuv_casadi.scenario.resolved import (
        DEFAULT_MARK,
        DERIVED_MARK,
        SPECIFIC_MARK,
        paper_vehicle_mass_kg,
        resolved_lines,
        scale_notes,
        scenario_notes,
    )
    from uuv_casadi.simulation.log import vehicle_columns

    if "step_test" in scenario_mapping(args.config):  # a step-test file: as steptest loads it
        return _check_step_test(args.config)
    scenario = load_scenario(args.config)  # every check a run makes before it starts
    vehicle_columns(scenario.vehicle, str(scenario.vehicle_path))  # its thrusters' columns
    given = scenario_mapping(args.config)
    lines = resolved_lines(scenario.settings, given, derived=derived_values(scenario))
    print(f"# {args.config}: valid (vehicle {scenario.vehicle_path}, "
          f"mother ship {scenario.mothership_path})")  # fmt: skip
    print(f"# every setting a run uses; '{DEFAULT_MARK.strip()}' marks what the file leaves "
          f"out, '{DERIVED_MARK.strip()}' what follows from the vehicle file")  # fmt: skip
    print("\n".join(lines))
    if scenario.plant is not None:  # the truth flown, beside the controller's model
        print("\n".join(plant_lines(scenario)))
    defaults = sum(DEFAULT_MARK in line for line in lines)
    derived = sum(line.endswith(DERIVED_MARK) for line in lines)
    specific = [line.rsplit("(", 1)[1][:-1] for line in lines if SPECIFIC_MARK in line]
    print(f"# {defaults} of {len(lines)} settings are code defaults, {derived} from the vehicle",
          file=sys.stderr)  # fmt: skip
    if specific:
        print(
            f"note: {len(specific)} scenario-specific settings left to generic code defaults, "
            f"not the paper scenario's: {', '.join(specific)}",
            file=sys.stderr,
        )
    mass = scenario.vehicle.rigid_body.mass_kg
    paper_mass = paper_vehicle_mass_kg()
    for note in scale_notes(scenario.settings, given, mass, paper_mass, scenario.vehicle):
        print(f"note: {note}", file=sys.stderr)
    for note in scenario_notes(scenario.settings):
        print(f"note: {note}", file=sys.stderr)
    _print_warnings(scenario.warnings)
    _print_budget(scenario, {})  # estimated: check compiles nothing
    return 0


def _print_budget(scenario, measured: dict, solvers: dict | None = None) -> None:
    """Each MPC phase's step against the scenario's `target:` (`codegen.budget`): a line
    each on stderr, and a `warning: budget:` line for each figure over it. `measured`:
    per phase, (instructions, text bytes, runtime state bytes) measured, None where not."""
    from uuv_casadi.codegen.budget import budget_lines, phase_cost
    from uuv_casadi.formulation.solvers import build_phase_solvers

    solvers = solvers or build_phase_solvers(scenario.vehicle, scenario.mpc)
    for phase, solver in solvers.items():
        target = scenario.settings.target
        cost = phase_cost(
            solver, *measured.get(phase, ()), precision=target.precision, board=target.board
        )
        line, over = budget_lines(cost, target)
        print(line, file=sys.stderr)
        for item in over:
            print(f"warning: budget: {item}", file=sys.stderr)


def _check_step_test(config: str) -> int:
    """`check` of a step-test file: every check `steptest` makes (`load_step_test`), then
    the test's settings with the PID's as flown (a `vehicle` value resolved)."""
    import dataclasses

    from uuv_casadi.scenario.resolved import DERIVED_MARK, plain
    from uuv_casadi.simulation.step_response import load_step_test

    test = load_step_test(config)
    pid = test.config.pid.for_vehicle(test.vehicle)
    print(f"# {config}: valid step test (vehicle {test.vehicle.name}, flown by `uuv-casadi "
          f"steptest`); '{DERIVED_MARK.strip()}' marks what follows from the vehicle")  # fmt: skip
    print("step_test:")
    for f in dataclasses.fields(test.config):
        if f.name != "pid":
            print(f"  {f.name}: {plain(getattr(test.config, f.name))}")
    print("  pid:")
    for f in dataclasses.fields(pid):
        value, stated = getattr(pid, f.name), getattr(test.config.pid, f.name)
        if dataclasses.is_dataclass(value):
            value = "{" + ", ".join(f"{k}: {v:.4g}" for k, v in vars(value).items()) + "}"
        elif isinstance(value, tuple):
            value = "[" + ", ".join(f"{v:.4g}" for v in value) + "]"
        mark = DERIVED_MARK if stated == "vehicle" and value != "vehicle" else ""
        print(f"    {f.name}: {plain(value)}{mark}")
    print(f"prediction: {{dt: {test.prediction.dt}, hold: {test.prediction.hold.value}}}")
    print(f"plant_step_s: {test.plant_step_s}")
    return 0


def _print_warnings(warnings: Sequence[str]) -> None:
    for warning in warnings:
        print(f"warning: {warning}", file=sys.stderr)


def _cmd_compare(args: argparse.Namespace) -> int:
    from pathlib import Path

    from uuv_casadi.reporting import compare_to_dir

    scenario, names = _load_for_run(args)
    start_ns = _start_ns(args, scenario)
    out = fresh_output(
        args.out, f"runs/{Path(args.config).stem}-compare", "comparison.json", args.force,
        "comparison",
    )  # fmt: skip
    compare_to_dir(scenario, names, out, args.seed, progress=not args.quiet, start_ns=start_ns)
    print((out / "comparison.md").read_text(), end="")
    print(f"wrote {out}/comparison.md, comparison.json")
    return 0


def _cmd_robustness(args: argparse.Namespace) -> int:
    from uuv_casadi.campaign.command import TRIALS_LOST
    from uuv_casadi.campaign.robustness import parse_levels, run_robustness
    from uuv_casadi.campaign.summary import markdown_table

    result = run_robustness(
        args.config, parse_levels(args.levels), args.trials, args.groups, args.controller,
        args.out, workers=args.workers, scheduler=args.scheduler, resume=args.resume,
        progress=not args.quiet, seed=args.seed, record=args.record,
    )  # fmt: skip
    print(markdown_table(result["table"]))
    print(result["note"])
    out = result["out"]
    print(f"wrote {out}/robustness.csv, robustness.md, robustness.png, summary.html")
    if result["lost"]:
        print(f"robustness: {result['lost']} trials could not finish; --resume flies them again",
              file=sys.stderr)  # fmt: skip
        return TRIALS_LOST
    return 0


def _cmd_steptest(args: argparse.Namespace) -> int:
    from pathlib import Path

    from uuv_casadi.scenario.examples import shipped_config
    from uuv_casadi.simulation.step_response import format_step_test, load_step_test, run_step_test

    path = Path(args.config) if args.config else shipped_config("step_test.yaml")
    test = load_step_test(path)
    out = output_folder(args.out or f"runs/{path.stem}")
    result = run_step_test(test)
    table = format_step_test(result)
    (out / "step_test.md").write_text(table)
    (out / "step_test.json").write_text(json.dumps(result, indent=2) + "\n")
    print(table, end="")
    print(f"wrote {out}/step_test.md, step_test.json")
    return 0


class _Parser(argparse.ArgumentParser):
    """argparse with the package's one-line errors (exit code 2), usage only on --help."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"uuv-casadi: error: {one_line(f'{self.prog}: {message}')}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="uuv-casadi", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    model = sub.add_parser(
        "model",
        help="inspect vehicle parameter files",
        description="Inspect a vehicle parameter file (`model show`) or write one from a "
        "URDF/xacro description (`model import`).",
    )
    model_sub = model.add_subparsers(dest="model_command", required=True)
    show = model_sub.add_parser(
        "show",
        help="parameters and derived quantities",
        description="Load FILE with every check and print its mass, buoyancy, the largest "
        "force per DOF, top speeds, the pitch restoring period, control and lag (--json: "
        "the same as JSON).",
    )
    show.add_argument("file", help="vehicle parameter YAML, e.g. models/han2025_uuv.yaml")
    show.add_argument("--json", action="store_true", help="print JSON instead of text")
    show.set_defaults(handler=_cmd_model_show)
    imp = model_sub.add_parser(
        "import",
        help="a vehicle file from a URDF/xacro description",
        description="Write a vehicle YAML from a URDF or xacro description with uuv_simulator "
        "/ DAVE plugins (mass, inertia, added mass, damping, thrusters); what the description "
        "lacks is asked for by option or said.",
    )
    imp.add_argument("description", help="URDF or xacro (uuv_simulator / DAVE plugins)")
    imp.add_argument("--out", required=True, help="the vehicle YAML to write")
    imp.add_argument("--arg", action="append", default=[], metavar="NAME:=VALUE",
                     help="a xacro argument (repeatable)")  # fmt: skip
    imp.add_argument("--package-path", action="append", default=[], metavar="DIR",
                     help="where $(find PKG) looks (repeatable)")  # fmt: skip
    imp.add_argument("--max-thrust", type=float, metavar="N",
                     help="thrust limit per unit [N] when the plugins state none")  # fmt: skip
    imp.add_argument("--thruster-manager", metavar="YAML",
                     help="or from uuv_simulator's thruster_manager.yaml max_thrust")  # fmt: skip
    imp.add_argument("--gravity", type=float, default=9.81, help="[m/s^2] (default 9.81)")
    imp.add_argument("--name", help="the vehicle's name (default: the robot's)")
    imp.set_defaults(handler=_cmd_model_import)

    codegen = sub.add_parser(
        "codegen",
        help="export each phase's MPC step as C",
        description="Export each phase's MPC step of CONFIG as dependency-free C into OUT "
        "(one folder per phase), the C controller runtime and the Cortex-M7 test firmware; "
        "unless --no-measure, build and time each phase on this machine. Prints a line per "
        "stage on stderr (a first build compiles for about a minute).",
    )
    codegen.add_argument("config", help="scenario YAML, e.g. configs/paper_docking.yaml")
    codegen.add_argument("--out", required=True, help="output folder; one subfolder per phase")
    codegen.add_argument(
        "--daqp-source",
        metavar="PATH",
        help="the daqp 0.5.1 sdist (daqp-0.5.1.tar.gz) or its unpacked folder, for machines "
        "without network (default: downloaded once from PyPI into the build cache)",
    )
    codegen.add_argument(
        "--no-measure",
        action="store_true",
        help="do not build and time the phases on this machine (README without timing)",
    )
    codegen.set_defaults(handler=_cmd_codegen)

    run = sub.add_parser(
        "run",
        help="simulate one docking mission",
        description="Simulate one docking mission into OUT. Exit code: 0 docked, 3 the mission "
        "failed (not docked, or ended by a failure cause), 2 bad input, 130 interrupted.",
    )
    run.add_argument("config", help="scenario YAML, e.g. configs/paper_docking.yaml")
    run.add_argument(
        "--controller", help="pid, mpc, qlpv_mpc, nmpc, sil or pil (default: the config's)"
    )
    run.add_argument(
        "--seed", type=seed_arg, default=None, help="random seed (default: the config's)"
    )
    run.add_argument(
        "--trial", type=int, default=None,
        help="replay campaign trial I of the config's campaign section (--seed: campaign seed)",
    )  # fmt: skip
    run.add_argument("--out", help="output folder (default: runs/<config>-<controller>)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--no-mcap", action="store_true", help="do not write run.mcap")
    run.add_argument("--start-time", metavar="TIME", help=_START_HELP)
    run.set_defaults(handler=_cmd_run)

    ident = sub.add_parser(
        "identify",
        help="identify added mass, damping and net buoyancy from a log (docs/vehicles.md)",
        description="Fit the chosen parameter groups of VEHICLE (the prior) to LOG.mcap's "
        "navigation, thrust per unit and current estimate by equation-error weighted least "
        "squares on the plant's 6-DOF equations; write IDENTIFIED.yaml (each value with its "
        "95 %% interval), identify.md/json (held-out prediction errors before and after) and "
        "identify.png into OUT, and warn about each parameter the log does not excite.",
    )
    ident.add_argument("log", metavar="LOG.mcap", help="an MCAP log (a run's run.mcap, a bag)")
    ident.add_argument("--vehicle", required=True, help="the prior vehicle file (YAML)")
    ident.add_argument(
        "--params",
        help="comma-separated groups: added_mass, linear_damping, quadratic_damping, "
        "net_buoyancy (default: the first three)",
    )
    ident.add_argument("--topics", help="topic map YAML, as replay's (navigation, current)")
    ident.add_argument(
        "--thrust-topic",
        default="/uuv/thrusters",
        help="Float64MultiArray of thrust per unit [N] (default: %(default)s)",
    )
    ident.add_argument(
        "--out", help="output folder (default: runs/<log>-identify, or -2, -3, ... if taken)"
    )
    ident.add_argument("--force", action="store_true", help="overwrite an earlier one in OUT")
    ident.set_defaults(handler=_cmd_identify)

    replay = sub.add_parser(
        "replay",
        help="feed a recorded log through the estimator and mission logic",
        description="Replay LOG.mcap's navigation, USBL and camera fixes, DVL current and "
        "contact at their timestamps through CONFIG's pose filter, mother-ship tracker, current "
        "estimate and mission state machine; write the estimates, the stage decisions, the NIS "
        "consistency and the fixes used or rejected into OUT.",
    )
    replay.add_argument("log", metavar="LOG.mcap", help="an MCAP log (a run's run.mcap, a bag)")
    replay.add_argument("--config", required=True, help="scenario YAML of the vehicle")
    replay.add_argument(
        "--topics", metavar="MAP.yaml", help="which topics hold the inputs (default: the toolkit's)"
    )
    replay.add_argument(
        "--controller", help="also step this controller open loop (pid, mpc, qlpv_mpc, ...)"
    )
    replay.add_argument(
        "--out", help="output folder (default: runs/<log>-replay, or -2, -3, ... if taken)"
    )
    replay.add_argument("--force", action="store_true", help="overwrite an earlier replay in OUT")
    replay.add_argument("--quiet", action="store_true", help="no stage lines on stderr")
    replay.set_defaults(handler=_cmd_replay)

    check = sub.add_parser(
        "check",
        help="validate a scenario without running it; print every setting it resolves to",
        description="Load CONFIG with every check the commands it is for make (a docking "
        "scenario: run, compare, suite, bench, montecarlo; a step_test: file: steptest), exit "
        "2 with one line if it is bad, and print the resolved settings, marking each one the "
        "file leaves out.",
    )
    check.add_argument("config", help="scenario YAML, e.g. configs/paper_docking.yaml")
    check.set_defaults(handler=_cmd_check)

    compare = sub.add_parser(
        "compare",
        help="run several controllers on the same seed",
        description="Fly CONFIG's mission once per controller on the same seed, each into "
        "OUT/<controller>/ (as `run` writes it), then comparison.md (a Table-2-style table), "
        "comparison.json and comparison_tracking.png (the errors overlaid, each run's end "
        "marked). An OUT holding an earlier comparison is not overwritten without --force.",
    )
    compare.add_argument("config", help="scenario YAML, e.g. configs/paper_docking.yaml")
    compare.add_argument(
        "--controllers", default="pid,mpc,qlpv_mpc",
        help="comma-separated: pid, mpc, qlpv_mpc, nmpc, sil, pil (default: pid,mpc,qlpv_mpc)",
    )  # fmt: skip
    compare.add_argument(
        "--seed", type=seed_arg, default=None, help="random seed (default: the config's)"
    )
    compare.add_argument(
        "--out", help="output folder (default: runs/<config>-compare, or -2, -3, ... if taken)"
    )
    compare.add_argument(
        "--force", action="store_true", help="overwrite an earlier comparison in OUT"
    )
    compare.add_argument("--quiet", action="store_true", help="no progress bars or stage lines")
    compare.add_argument("--start-time", metavar="TIME", help=_START_HELP)
    compare.set_defaults(handler=_cmd_compare)

    examples = sub.add_parser(
        "examples",
        help="write the shipped scenarios and vehicle files into a folder",
        description="Write the shipped configs/ (incl. configs/scenarios/) and models/ into "
        "DIR, laid out as in the repository so the files' relative paths resolve. Refuses "
        "to overwrite an existing file unless --force.",
    )
    examples.add_argument("dir", metavar="DIR", help="folder to write configs/ and models/ into")
    examples.add_argument("--force", action="store_true", help="overwrite existing files")
    examples.set_defaults(handler=_cmd_examples)

    migrate = sub.add_parser(
        "migrate",
        help="rewrite a configuration file of an older schema in today's",
        description="Print FILE (a scenario, campaign, step-test, vehicle or mother-ship "
        "file) rewritten to the current schema: every renamed key as its replacement, "
        "'schema:' stated, comments kept where the rewrite is line by line. With "
        "--in-place, rewrite FILE and keep the original as FILE.bak.",
    )
    migrate.add_argument("file", metavar="FILE", help="the YAML file to migrate")
    migrate.add_argument(
        "--in-place", action="store_true", help="rewrite FILE (the original kept as FILE.bak)"
    )
    migrate.add_argument(
        "--kind", choices=["scenario", "vehicle", "mothership"],
        help="what FILE is (default: told by its keys)",
    )  # fmt: skip
    migrate.set_defaults(handler=_cmd_migrate)

    step = sub.add_parser(
        "steptest",
        help="4-DOF step test: prediction error per model variant",
        description="Fly the step test of CONFIG (a scenario with a step_test: section) and "
        "print each prediction model variant's RMS error.",
    )
    step.add_argument(
        "config", nargs="?", default=None,
        help="step-test scenario YAML (default: the shipped configs/step_test.yaml)",
    )  # fmt: skip
    step.add_argument("--out", help="output folder (default: runs/<config>)")
    step.set_defaults(handler=_cmd_steptest)

    bench = sub.add_parser(
        "bench",
        help="per-step solve time per phase and backend",
        description="Record CONFIG's own flight (cached by content), then time every phase's "
        "MPC step on those inputs per backend (compiled C, CasADi, IPOPT): a table of median, "
        "p99 and max per step, with DAQP's iterations. A line per stage on stderr.",
    )
    bench.add_argument(
        "config", nargs="?", default=None,
        help="scenario YAML; its vehicle's flight is recorded and timed "
        "(default: the shipped configs/paper_docking.yaml)",
    )  # fmt: skip
    bench.add_argument("--backend", default="all", help="c, casadi, ipopt or all (default: all)")
    bench.add_argument(
        "--steps", type=int, default=None, help="recorded steps per phase (default: all)"
    )
    bench.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    bench.add_argument(
        "--qp-solver", choices=["daqp", "qrqp"], help="override every phase's QP solver"
    )
    bench.set_defaults(handler=_cmd_bench)
    add_montecarlo_parser(sub)
    add_suite_parser(sub)
    robust = sub.add_parser(
        "robustness",
        help="docking success against the model-error level (campaigns on Dask)",
        description=(
            "For each level e, a campaign whose plant has each coefficient of the groups "
            "drawn in [1 - e, 1 + e] x nominal (e = 0: the nominal plant), the same trials at "
            "every level; writes OUT/robustness.csv, .md, .png and summary.html. Exit code: "
            "0, 4 when trials could not finish (--resume flies them again), 2 bad input."
        ),
    )
    robust.add_argument("config", help="scenario YAML (its campaign: section, if any)")
    robust.add_argument(
        "--levels", default="0,0.1,0.2,0.3,0.4,0.5",
        help="model-error levels e, comma-separated (default: 0,0.1,0.2,0.3,0.4,0.5)",
    )  # fmt: skip
    robust.add_argument("--trials", type=int, default=None, help="trials per level")
    robust.add_argument(
        "--groups", default="all",
        help="all (the hydrodynamic coefficients together) and/or groups one at a time: mass, "
        "inertia, added_mass, linear_damping, quadratic_damping, thruster_efficiency "
        "(default: all)",
    )  # fmt: skip
    robust.add_argument("--controller", help="pid, mpc, qlpv_mpc or sil (default: the config's)")
    robust.add_argument("--seed", type=seed_arg, default=None, help="campaign seed")
    robust.add_argument("--out", help="output folder (default: runs/<config>-robustness)")
    robust.add_argument("--resume", action="store_true", help="complete OUT's sweep")
    add_dask_arguments(robust)
    robust.set_defaults(handler=_cmd_robustness)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        return _dispatch(args)


def _show_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: object = None,
    line: str | None = None,
) -> None:
    """A configuration file's deprecation as one ``warning:`` line; others as Python's."""
    from uuv_casadi.migrations import ConfigDeprecationWarning

    if issubclass(category, ConfigDeprecationWarning):
        print(f"warning: {one_line(message)}", file=sys.stderr)
    else:
        sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))


def _dispatch(args: argparse.Namespace) -> int:
    try:
        return args.handler(args)
    except UserError as exc:
        print(f"uuv-casadi: error: {_describe_error(exc, MAX_MESSAGE_CHARS)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("uuv-casadi: interrupted", file=sys.stderr)
        return 130
    except BaseException as exc:  # a bug, not bad input: one line unless debugging
        if isinstance(exc, SystemExit) or os.environ.get("UUV_CASADI_DEBUG"):
            raise
        if isinstance(exc, OSError) and exc.filename and exc.errno in _REFUSED_FILE_ERRNOS:
            reason = exc.strerror or type(exc).__name__  # the environment, not a bug
            print(f"uuv-casadi: error: {one_line(f'{exc.filename}: {reason}')}", file=sys.stderr)
            return 2
        print(
            f"uuv-casadi: internal error: {_describe_error(exc, 200, with_type=True)}"
            " (set UUV_CASADI_DEBUG=1 for the traceback)",
            file=sys.stderr,
        )
        return 1


#: A file the environment refused (not a folder, no permission, read-only, full, exists):
#: bad input or environment, exit 2 with the path, wherever in a command it happens.
_REFUSED_FILE_ERRNOS = frozenset(
    getattr(errno, name) for name in ("ENOTDIR", "EISDIR", "EACCES", "EPERM", "EROFS",
                                      "ENOSPC", "EDQUOT", "EEXIST") if hasattr(errno, name)
)  # fmt: skip


def _describe_error(exc: BaseException, limit: int, with_type: bool = False) -> str:
    """One printable line for any exception, whatever its message (never raises)."""
    try:
        message = str(exc)
    except Exception:  # a broken __str__
        message = ""
    name = type(exc).__name__
    text = f"{name}: {message}" if with_type and message else (message or name)
    return one_line(text, limit)


if __name__ == "__main__":
    sys.exit(main())
