"""Draw a run folder's figures again from its files, as `uuv-casadi run` draws them: after a
change to the figures, or for a run still flying (its timeseries.csv is streamed; without
metrics.json no end is marked: the run is not over).

    python scripts/plot_run.py RUN_DIR [--config configs/paper_docking.yaml] [--controller pil]

The controller is metrics.json's, else `--controller` (default: the config's). Writes
tracking.png, trajectory_3d.png, thrust.png and solve_time.png into RUN_DIR (or `--out`).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from uuv_casadi.controller.interface import ControllerKind
from uuv_casadi.reporting import plot_run_figures, read_timeseries
from uuv_casadi.scenario import load_scenario


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", help="a run's folder (timeseries.csv, metrics.json)")
    parser.add_argument("--config", default="configs/paper_docking.yaml", help="its scenario")
    parser.add_argument("--controller", help="without metrics.json: the run's controller")
    parser.add_argument("--out", help="where to write the figures (default: RUN_DIR)")
    args = parser.parse_args()
    folder = Path(args.run_dir)
    scenario = load_scenario(args.config)
    metrics_path = folder / "metrics.json"
    metrics = json.loads(metrics_path.read_text()) if metrics_path.is_file() else {}
    name = metrics.get("controller") or args.controller
    kind = ControllerKind(name or scenario.settings.controllers.default.value)
    ts = read_timeseries(folder / "timeseries.csv")
    out = Path(args.out) if args.out else folder
    out.mkdir(parents=True, exist_ok=True)
    plot_run_figures(scenario, kind, ts, metrics, out)
    print(f"{kind.value}: {len(ts['t'])} rows to t = {ts['t'][-1]:.2f} s; figures in {out}/")


if __name__ == "__main__":
    main()
