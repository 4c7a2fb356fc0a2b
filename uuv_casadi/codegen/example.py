"""Build an export folder with `make` and run its example program on recorded inputs:
timed (the timing line), or in print mode (``-p``: every output of every record, exactly)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uuv_casadi.codegen.compiler import CodegenError, find_compiler

_TIMING = re.compile(
    r"timing: records=(\d+) calls=(\d+) median_ms=([\d.eE+-]+) p99_ms=([\d.eE+-]+) "
    r"max_ms=([\d.eE+-]+)"
)
_ITERATIONS = re.compile(
    r"iterations: median=([\d.eE+-]+) max=([\d.eE+-]+) skipped=(\d+) cold=(\d+) warm=(\d+) "
    r"fallback=(\d+)"
)


@dataclass(frozen=True)
class Iterations:
    """DAQP's iterations per call of a run (median, max) and how the calls started
    (`abi.WarmStart`: counts of skipped, cold, warm and fallback calls)."""

    median: float
    max: float
    skipped: int
    cold: int
    warm: int
    fallback: int


@dataclass(frozen=True)
class PureCTiming:
    """The example program's per-call times [ms] and, for a DAQP step, its iterations."""

    records: int
    calls: int
    median_ms: float
    p99_ms: float
    max_ms: float
    iterations: Iterations | None = None


def make(folder: Path, target: str = "all", env: dict[str, str] | None = None) -> None:
    """Run `make TARGET` in an export folder (`env`: extra variables such as a cross CC);
    the output goes to folder/make.log (make-TARGET.log for another target)."""
    make_bin = shutil.which("make")
    if make_bin is None:
        raise CodegenError("`make` is not on PATH; install make to build the exported example")
    env = {**os.environ, "CC": find_compiler(), **(env or {})}
    log = folder / ("make.log" if target == "all" else f"make-{target}.log")
    with log.open("w") as handle:
        proc = subprocess.run(
            [make_bin, "-C", str(folder), target],
            stdout=handle,
            stderr=subprocess.STDOUT,
            env=env,
            check=False,
        )
    if proc.returncode != 0:
        raise CodegenError(
            f"`make {target}` in {folder} failed (exit {proc.returncode}); see {log}"
        )


def run_example(
    folder: Path, symbol: str, records: Path, reps: int = 1, cold: bool = False
) -> PureCTiming:
    """Run ``<symbol>_example [-c] records reps`` and parse its timing and iterations lines
    (`cold`: every call starts its QP cold, as from a fresh iw)."""
    exe = folder / f"{symbol}_example"
    flags = ["-c"] if cold else []
    proc = subprocess.run(
        [str(exe), *flags, str(records), str(reps)], capture_output=True, text=True, check=False
    )
    match = _TIMING.search(proc.stdout)
    if proc.returncode != 0 or match is None:
        raise CodegenError(
            f"{exe} failed (exit {proc.returncode}): {(proc.stderr or proc.stdout).strip()[:200]}"
        )
    records_n, calls, median, p99, worst = match.groups()
    found = _ITERATIONS.search(proc.stdout)
    iterations = None
    if found is not None:
        i_median, i_max, *starts = found.groups()
        iterations = Iterations(float(i_median), float(i_max), *(int(n) for n in starts))
    return PureCTiming(
        int(records_n), int(calls), float(median), float(p99), float(worst), iterations
    )


def parse_outputs(text: str) -> list[np.ndarray]:
    """The print mode's records: one array of every output value per ``out:`` line (C99
    hex floats, so exact)."""
    return [
        np.array([float.fromhex(v) for v in line.split()[1:]])
        for line in text.splitlines()
        if line.startswith("out:")
    ]


def example_outputs(exe: Path, records: Path, runner: Sequence[str] = ()) -> list[np.ndarray]:
    """Run an example program in print mode on `records` and return every record's outputs.

    `runner` prefixes the command, e.g. ``("qemu-aarch64",)`` for a cross-compiled program.
    """
    proc = subprocess.run(
        [*runner, str(exe), "-p", str(records)], capture_output=True, text=True, check=False
    )
    if proc.returncode != 0:
        message = (proc.stderr or proc.stdout).strip()[:200]
        raise CodegenError(f"{exe} -p failed (exit {proc.returncode}): {message}")
    return parse_outputs(proc.stdout)
