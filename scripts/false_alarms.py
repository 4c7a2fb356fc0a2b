"""The thruster-health detector's false alarms over a fault-free campaign.

Flies trials 0..N-1 of CONFIG's ``campaign:`` section (each the same mission `montecarlo`
flies as that trial: `campaign.trials.replay_scenario`) with its default controller and
the detector as configured (`controllers.fault_detection`, on by default), and counts the
units declared failed (``thruster_failed`` events). CONFIG must state no ``faults:`` and
no ``thruster_failure`` axis: every declaration is then a false alarm. Prints one line per
trial that had one, then the totals; writes nothing. Exit 0 when there were none, 1 when
there were.

    python scripts/false_alarms.py configs/montecarlo_table3.yaml --trials 200 --workers 2
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor

from uuv_casadi.campaign.trials import replay_scenario
from uuv_casadi.errors import UserError
from uuv_casadi.scenario import load_scenario


def _fly(config: str, index: int) -> tuple[int, bool, list[str]]:
    """(trial, docked, the units declared failed) of campaign trial `index`."""
    from uuv_casadi.simulation.mission_loop import run_mission
    from uuv_casadi.simulation.registry import build_controller

    scenario, seed = replay_scenario(load_scenario(config), index)
    kind = scenario.settings.controllers.default
    controller = build_controller(scenario, kind)
    try:
        result = run_mission(scenario, controller, kind, seed=seed)
    finally:
        controller.close()
    declared = [e["unit"] for e in result.events if e["kind"] == "thruster_failed"]
    return index, bool(result.success), declared


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("config", help="scenario YAML with a campaign: section, no faults")
    parser.add_argument("--trials", type=int, default=None, help="default: the campaign's")
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    args = parser.parse_args()
    try:
        scenario = load_scenario(args.config)
    except UserError as exc:
        print(f"false_alarms: {exc}", file=sys.stderr)
        return 2
    campaign = scenario.settings.campaign
    if campaign is None or scenario.settings.faults or campaign.thruster_failure is not None:
        print(
            f"false_alarms: {args.config}: expected a campaign: section without faults: or "
            "thruster_failure (a declaration must be a false alarm)",
            file=sys.stderr,
        )
        return 2
    if not scenario.settings.controllers.fault_detection.enabled:
        print(f"false_alarms: {args.config}: controllers.fault_detection is off", file=sys.stderr)
        return 2
    trials = args.trials or campaign.total_trials or 1
    alarms = docked = 0
    with ProcessPoolExecutor(max(1, args.workers)) as pool:
        runs = pool.map(_fly, [args.config] * trials, range(trials))
        for index, success, declared in runs:
            docked += success
            if declared:
                alarms += len(declared)
                print(f"trial {index}: declared {' '.join(declared)}")
    print(f"{trials} trials, {docked} docked, {alarms} units declared failed (false alarms)")
    return 1 if alarms else 0


if __name__ == "__main__":
    sys.exit(main())
