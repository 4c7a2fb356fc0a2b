"""The paper mission flown processor-in-the-loop, beside the same mission under `uuv_sil`.

Flies the scenario with ``--controller sil`` (the C runtime on the host) and ``--controller
pil`` (the same runtime on the scenario's ``target.board``, QEMU's Cortex-M7 by default,
over its UART), writes both runs' folders under runs/, and prints whether the board
docked, its largest difference from the host in every logged column and metric, the
stages both flew and both terminal errors, its instructions per step per phase (median,
p99, max) with the estimate at the target's clock and the share of the period, its image
and stack, and the wall time (README's PIL table is this output). The host's `sil` runtime
is always the double build: for a single-precision target (``target.precision: single``,
configs/paper_docking_m4f.yaml) the comparison is the single build on the board against
the double one.

    python scripts/pil_mission.py [configs/paper_docking.yaml] [--duration S]
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from uuv_casadi.controller.interface import ControllerKind
from uuv_casadi.reporting import run_to_dir
from uuv_casadi.scenario import load_scenario

#: Left out of the comparison: timings, the board's own figures, and the runtime state's
#: size (a 32-bit build's pointers are half the host's).
TIMING = {
    "solve_ms", "solve_time_ms", "round_trip_ms", "wall_time_s", "target", "runtime_state_bytes",
}  # fmt: skip


def _columns(folder: Path) -> dict[str, np.ndarray]:
    with (folder / "timeseries.csv").open() as handle:
        rows = list(csv.reader(handle))
    values = {}
    for k, name in enumerate(rows[0]):
        try:
            values[name] = np.array([float(r[k]) if r[k] else np.nan for r in rows[1:]])
        except ValueError:
            continue  # a text column (the phase, the failure cause): compared as metrics
    return values


def _stages(folder: Path) -> list[tuple[str, float]]:
    """The mission's stage changes (stage entered, time [s]) from the run's events."""
    events = json.loads((folder / "events.json").read_text())
    return [(e["to"], round(e["t"], 6)) for e in events if e.get("kind") == "stage_change"]


def _numbers(doc, path=()):
    """Every number in a metrics document, by its key path (timings left out)."""
    if isinstance(doc, dict):
        for key, value in doc.items():
            if key not in TIMING:
                yield from _numbers(value, (*path, key))
    elif isinstance(doc, bool | int | float):
        yield path, float(doc)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", default="configs/paper_docking.yaml")
    parser.add_argument("--duration", type=float, help="fly only the first S seconds")
    args = parser.parse_args()
    scenario = load_scenario(args.config)
    if args.duration:
        sim = dataclasses.replace(scenario.settings.simulation, duration_s=args.duration)
        settings = dataclasses.replace(scenario.settings, simulation=sim)
        scenario = dataclasses.replace(scenario, settings=settings)
    runs, walls = {}, {}
    for kind in (ControllerKind.SIL, ControllerKind.PIL):
        folder = Path("runs") / f"{scenario.path.stem}-{kind.value}-pil-mission"
        started = time.perf_counter()
        _, metrics = run_to_dir(scenario, kind, folder, progress=False, plots=False)
        walls[kind], runs[kind] = time.perf_counter() - started, (folder, metrics)
    (sil_dir, sil), (pil_dir, pil) = runs[ControllerKind.SIL], runs[ControllerKind.PIL]
    a, b = _columns(sil_dir), _columns(pil_dir)
    column_diff = max(
        float(np.nanmax(np.abs(a[n] - b[n]), initial=0.0))
        for n in a
        if n not in TIMING and n in b and np.isfinite(a[n]).any()
    )
    theirs = dict(_numbers(sil))
    metric_diff = max(abs(v - theirs[p]) for p, v in _numbers(pil) if p in theirs)
    target = pil["target"]
    print(f"docked: {pil.get('success')} (sil: {sil.get('success')})")
    print(f"largest difference from sil: columns {column_diff:.3g}, metrics {metric_diff:.3g}")
    stages = [_stages(sil_dir), _stages(pil_dir)]
    print(f"stages: {'the same' if stages[0] == stages[1] else 'different'}: {stages[1]}")
    for which in ("terminal_error", "terminal_error_tracked"):
        a, b = sil.get(which) or {}, pil.get(which) or {}
        diffs = ", ".join(
            f"{key} {b[key]:.6g} (sil {a[key]:.6g}, diff {b[key] - a[key]:+.2g})"
            for key in a
            if key in b and a[key] is not None and b[key] is not None
        )
        print(f"{which}: {diffs}")
    clock = target["reference_clock_hz"] / 1e6
    for phase, f in target["phases"].items():
        c = f["instructions"]
        print(
            f"{phase:6} {f['steps']} steps: instructions median {c['median'] / 1e6:.3f} M, "
            f"p99 {c['p99'] / 1e6:.3f} M, max {c['max'] / 1e6:.3f} M; at {clock:g} MHz "
            f"{f['max_ms_at_reference_clock']:.2f} ms max, "
            f"{100 * f['max_share_of_period']:.2f} % of the period"
        )
        if "worst_case_instructions" in f:
            print(
                f"       at the iteration limit ({f['iteration_limit']}; "
                f"{f['instructions_per_iteration'] / 1e3:.1f} k instructions per iteration "
                f"fitted): {f['worst_case_instructions'] / 1e6:.1f} M instructions, "
                f"{100 * f['worst_case_share_of_period']:.0f} % of the period at {clock:g} MHz"
            )
    sizes = target["image_bytes"]
    print(
        f"image text {sizes['text']} B, data {sizes['data']} B, bss {sizes['bss']} B; "
        f"stack high water {target['stack_high_water_bytes']} B; runtime state "
        f"{pil.get('runtime_state_bytes')} B"
    )
    print(
        f"wall time: pil {walls[ControllerKind.PIL]:.0f} s, sil {walls[ControllerKind.SIL]:.0f} s"
    )
    print(json.dumps({"pil_round_trip_ms": pil.get("round_trip_ms")}))


if __name__ == "__main__":
    main()
