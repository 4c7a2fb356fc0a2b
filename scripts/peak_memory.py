"""Peak resident memory of each CLI command on the paper scenario (GNU `/usr/bin/time -v`).

    python scripts/peak_memory.py [--campaign-trials N]

Prints one row per command: its exit code, wall time and maximum resident set size. GNU
time reports the largest of the process and its waited-for children, so a campaign's row
is an upper bound on its parent process. Outputs go to a temporary folder.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TIME = "/usr/bin/time"
PAPER = "configs/paper_docking.yaml"
TABLE3 = "configs/montecarlo_table3.yaml"


def peak_kib(command: list[str]) -> tuple[int, float, int]:
    """(exit code, wall s, max RSS KiB) of `command` under GNU time."""
    started = time.perf_counter()
    proc = subprocess.run([TIME, "-v", *command], capture_output=True, text=True, check=False)
    wall = time.perf_counter() - started
    found = re.search(r"Maximum resident set size \(kbytes\): (\d+)", proc.stderr)
    if found is None:
        sys.exit(f"{TIME} -v gave no maximum resident set size for {' '.join(command)}")
    return proc.returncode, wall, int(found.group(1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--campaign-trials", type=int, default=40, help="campaign row trials")
    args = parser.parse_args()
    if not Path(TIME).is_file():
        sys.exit(f"{TIME} is missing (Debian: apt-get install time)")
    cli = [sys.executable, "-m", "uuv_casadi.cli"]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        commands = {
            "check": [*cli, "check", PAPER],
            "run": [*cli, "run", PAPER, "--quiet", "--out", str(out / "run")],
            "compare": [*cli, "compare", PAPER, "--quiet", "--out", str(out / "compare")],
            "bench": [*cli, "bench", PAPER],
            "codegen": [*cli, "codegen", PAPER, "--out", str(out / "export")],
            "steptest": [*cli, "steptest", "--out", str(out / "steptest")],
            "model show": [*cli, "model", "show", "models/han2025_uuv.yaml"],
            f"montecarlo ({args.campaign_trials} trials, 2 workers)": [
                *cli, "montecarlo", TABLE3, "--trials", str(args.campaign_trials),
                "--controller", "qlpv_mpc", "--workers", "2", "--quiet", "--out",
                str(out / "campaign"),
            ],
            "suite (seed 0, 2 workers)": [
                *cli, "suite", "--seeds", "0", "--workers", "2", "--quiet", "--out",
                str(out / "suite"),
            ],
        }  # fmt: skip
        print("| command | exit | wall [s] | peak RSS [MB] |")
        print("| --- | --- | --- | --- |")
        for name, command in commands.items():
            code, wall, kib = peak_kib(command)
            print(f"| {name} | {code} | {wall:.1f} | {kib / 1024:.0f} |", flush=True)


if __name__ == "__main__":
    main()
