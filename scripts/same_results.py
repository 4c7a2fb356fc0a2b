"""Whether two run folders hold the same flight, bit for bit, except wall-clock timing.

Compares `timeseries.csv` cell by cell as text (columns ending `_ms` are wall time and
skipped) and the metrics both `metrics.json` files have (keys with `_ms` skipped); keys
only one has are listed. Exit 0 when the same, 1 when not.

    python scripts/same_results.py runs/before runs/after
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path


def _timing(name: str) -> bool:
    return name.endswith(("_ms", "wall_time_s")) or "_ms_" in name


def compare(a: Path, b: Path) -> list[str]:
    """The differences between run folders `a` and `b`, one line each (none: the same)."""
    out = []
    with (a / "timeseries.csv").open() as fa, (b / "timeseries.csv").open() as fb:
        ra, rb = list(csv.reader(fa)), list(csv.reader(fb))
    if ra[0] != rb[0]:
        out.append(f"columns differ: {sorted(set(ra[0]) ^ set(rb[0]))}")
    if len(ra) != len(rb):
        out.append(f"rows differ: {len(ra) - 1} vs {len(rb) - 1}")
    kept = [i for i, name in enumerate(ra[0]) if not _timing(name)]
    pairs = zip(ra[1:], rb[1:], strict=False)  # unequal lengths said above
    cells = sum(x[i] != y[i] for x, y in pairs for i in kept if i < len(y))
    if cells:
        out.append(f"{cells} timeseries cells differ")
    ma = json.loads((a / "metrics.json").read_text())
    mb = json.loads((b / "metrics.json").read_text())
    for key in sorted(set(ma) & set(mb)):
        if not _timing(key) and ma[key] != mb[key]:
            out.append(f"metrics.{key}: {ma[key]!r} vs {mb[key]!r}")
    only = sorted(set(ma) ^ set(mb))
    if only:
        print(f"note: metrics only one run has: {only}")
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a", type=Path)
    parser.add_argument("b", type=Path)
    args = parser.parse_args()
    for folder in (args.a, args.b):
        if not (folder / "timeseries.csv").is_file() or not (folder / "metrics.json").is_file():
            print(f"error: {folder}: expected a run folder (timeseries.csv, metrics.json)")
            return 2
    differences = compare(args.a, args.b)
    print("\n".join(differences) or f"same: {args.a} and {args.b} (timing columns aside)")
    return 1 if differences else 0


if __name__ == "__main__":
    sys.exit(main())
