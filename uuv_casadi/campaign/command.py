"""``uuv-casadi montecarlo``: run a campaign and print its summary table."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uuv_casadi.errors import MISSION_FAILED, UserError, one_line

#: Exit code of `montecarlo` and `suite` when some trials could not finish (their tasks were
#: lost: the worker died on every attempt, or no worker was left); stderr says how many.
TRIALS_LOST = 4


def _report_lost(command: str, lost: int, total: int, where: str, rerun: str) -> int:
    """One line on stderr about `lost` of `total` trials that could not finish; the exit
    code (`TRIALS_LOST`, or 0 when none was lost)."""
    if not lost:
        return 0
    text = (
        f"{command}: {lost} of {total} trials could not finish (their worker was lost; "
        f"causes in {where}); {rerun}"
    )
    print(one_line(text, 300), file=sys.stderr)
    return TRIALS_LOST


def _cmd_montecarlo(args: argparse.Namespace) -> int:
    from uuv_casadi.campaign.dashboard import parquet_available
    from uuv_casadi.campaign.runner import run_campaign
    from uuv_casadi.campaign.summary import summary_markdown

    names = None
    if args.controllers is not None:
        names = [n.strip() for n in args.controllers.split(",") if n.strip()]
        if not names:
            raise UserError("--controllers: expected a comma-separated list, e.g. pid,qlpv_mpc")
    elif args.controller is not None:
        names = [args.controller]
    summary = run_campaign(
        args.config,
        trials=args.trials,
        controllers=names,
        out_dir=args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        resume=args.resume,
        progress=not args.quiet,
        seed=args.seed,
        record=args.record,
    )
    print(summary_markdown(summary), end="")
    out = args.out or f"runs/{Path(args.config).stem}-montecarlo"
    parquet = ", trials.parquet" if parquet_available() else ""
    print(f"wrote {out}/trials.csv{parquet}, summary.json, summary.md, summary.html")
    lost = sum(len(v) for v in summary.get("lost_trials", {}).values())
    total = summary["campaign"]["trials"] * len(summary["campaign"]["controllers"])
    return _report_lost("montecarlo", lost, total, f"{out}/trials.csv", "--resume flies them again")


def seed_arg(text: str) -> int:
    """A --seed value: an integer in [0, 2**63) (numpy's SeedSequence takes no negative)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if not 0 <= value < 2**63:
        raise argparse.ArgumentTypeError(f"expected 0 <= seed < 2**63, got {value}")
    return value


def add_dask_arguments(parser: argparse.ArgumentParser) -> None:
    """Where the tasks run (--workers K local processes | --scheduler ADDRESS), --quiet and
    --record."""
    parser.add_argument(
        "--record", choices=["failed", "all"], default=None,
        help="write those flights' MCAP logs into OUT/logs/ (failed: flown again, recorded)",
    )  # fmt: skip
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=int, default=None, help="local worker processes (default: one per core)"
    )
    where.add_argument(
        "--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``montecarlo`` on the CLI's subparsers; returns its parser."""
    mc = subparsers.add_parser(
        "montecarlo",
        help="Monte Carlo docking campaign over the config's campaign: section, on Dask",
        description=(
            "Run every (controller, trial) of the scenario's campaign: section on a Dask "
            "LocalCluster (or an existing scheduler), streaming one row per trial to "
            "OUT/trials.csv; then OUT/summary.json, summary.md, figures, summary.html "
            "(one page) and, with pyarrow installed, trials.parquet. Exit code: 0, 4 when "
            "trials could not finish (their worker was lost; --resume flies them again), 2 "
            "bad input."
        ),
    )
    mc.add_argument("config", help="scenario YAML with a campaign: section")
    mc.add_argument(
        "--trials", type=int, default=None, help="number of trials (default: the campaign's)"
    )
    which = mc.add_mutually_exclusive_group()
    which.add_argument("--controller", help="pid, mpc, qlpv_mpc or sil (default: the config's)")
    which.add_argument("--controllers", help="several, side by side, e.g. pid,qlpv_mpc")
    mc.add_argument(
        "--seed", type=seed_arg, default=None, help="campaign seed (default: the config's)"
    )
    mc.add_argument("--out", help="output folder (default: runs/<config>-montecarlo)")
    mc.add_argument(
        "--resume", action="store_true", help="complete OUT's campaign; finished trials stay"
    )
    add_dask_arguments(mc)
    mc.set_defaults(handler=_cmd_montecarlo)
    return mc


def seeds_arg(text: str) -> list[int]:
    """A --seeds value: a range ``0-4`` or a list ``0,3,7`` of seeds (`seed_arg` each)."""
    parts = [p.strip() for p in text.split(",") if p.strip()]
    seeds: list[int] = []
    for part in parts:
        lo, dash, hi = part.partition("-")
        if dash:
            first, last = seed_arg(lo), seed_arg(hi)
            if last < first or last - first >= 1000:
                raise argparse.ArgumentTypeError(f"expected a range a-b, a <= b < a + 1000: {part}")
            seeds += range(first, last + 1)
        else:
            seeds.append(seed_arg(part))
    if not seeds or len(set(seeds)) != len(seeds):
        raise argparse.ArgumentTypeError(f"expected distinct seeds, e.g. 0-4 or 0,3,7: {text!r}")
    return seeds


def _cmd_suite(args: argparse.Namespace) -> int:
    from uuv_casadi.campaign.suite import SUITE_CSV, SUITE_MD, run_suite, suite_table
    from uuv_casadi.campaign.summary import markdown_table
    from uuv_casadi.campaign.trials import is_lost

    rows = run_suite(
        args.scenarios or _default_suite(args.quiet), args.seeds, args.controller, args.out,
        workers=args.workers, scheduler=args.scheduler, progress=not args.quiet,
        record=args.record,
    )  # fmt: skip
    print(markdown_table(suite_table(rows)))
    docked = sum(r.get("success") is True for r in rows)
    print(f"{docked}/{len(rows)} flights docked; wrote {args.out}/{SUITE_CSV}, {SUITE_MD}")
    lost = sum(is_lost(r) for r in rows)
    if lost:
        where = f"{args.out}/{SUITE_CSV}"
        return _report_lost("suite", lost, len(rows), where, "run the suite again")
    return 0 if docked == len(rows) else MISSION_FAILED


def _default_suite(quiet: bool) -> list[Path]:
    """The suite `suite` flies when given no files: ``configs/scenarios/`` of the current
    folder if there is one (a checkout, or `uuv-casadi examples .`), else the shipped one,
    which the installed package carries (said on stderr unless `quiet`)."""
    from uuv_casadi.scenario.examples import shipped_config

    local = Path("configs/scenarios")
    if local.is_dir():
        return [local]
    shipped = shipped_config("scenarios")
    if not quiet:
        print(
            f"suite: no configs/scenarios/ here; flying the shipped suite ({shipped}); "
            "`uuv-casadi examples DIR` writes it out to edit",
            file=sys.stderr,
        )
    return [shipped]


def add_suite_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``suite`` on the CLI's subparsers; returns its parser."""
    suite = subparsers.add_parser(
        "suite",
        help="fly every scenario of a folder on several seeds; print one table",
        description=(
            "Fly each scenario file (a folder: its *.yaml) on each seed, on Dask, and print "
            "one line per scenario: docked seeds, docking times, worst terminal errors, "
            "failures. Writes OUT/suite.csv (one row per flight) and OUT/suite.md. Exit "
            "code: 0 when every flight docked, 3 otherwise, 4 when flights could not "
            "finish (their worker was lost), 2 bad input."
        ),
    )
    suite.add_argument(
        "scenarios", nargs="*", default=[],
        help="scenario files or folders (default: configs/scenarios, else the shipped suite)",
    )  # fmt: skip
    suite.add_argument(
        "--seeds", type=seeds_arg, default=list(range(5)), help="e.g. 0-4 (default) or 0,3,7"
    )
    suite.add_argument(
        "--controller", default="qlpv_mpc", choices=["pid", "mpc", "qlpv_mpc", "sil"],
        help="the controller every flight uses (default: qlpv_mpc)",
    )  # fmt: skip
    suite.add_argument("--out", default="runs/suite", help="output folder (default: runs/suite)")
    add_dask_arguments(suite)
    suite.set_defaults(handler=_cmd_suite)
    return suite
