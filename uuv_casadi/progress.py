"""Progress of long commands on stderr: a line per stage, and the run's bar of simulated time.

`Stages` prints one line as each stage of a command starts (``codegen``, ``bench``,
``replay``, ``compare``'s builds) and, at the next, how long the last one took, so a
minute-long compile is never silent. `SimulatedTimeBar` is ``run``'s tqdm bar of simulated
seconds; it starts at the first simulated step, so its rate and ETA never include the
controller's build or compile before it.
"""

from __future__ import annotations

import sys
import time

from tqdm import tqdm


class Stages:
    """One stderr line per stage: ``<prefix>: <stage> ...`` and, when the next starts or
    `done` is called, ``(<seconds> s)`` for the last one. `enabled` False: silent."""

    def __init__(self, prefix: str, enabled: bool = True) -> None:
        self.prefix, self.enabled = prefix, enabled
        self._started: float | None = None

    def __call__(self, stage: str) -> None:
        self._close()
        if self.enabled:
            print(f"{self.prefix}: {stage} ...", file=sys.stderr, flush=True)
        self._started = time.monotonic()

    def done(self) -> None:
        self._close()

    def _close(self) -> None:
        if self._started is not None and self.enabled:
            took = time.monotonic() - self._started
            print(f"{self.prefix}:   took {took:.1f} s", file=sys.stderr, flush=True)
        self._started = None


class SimulatedTimeBar:
    """``run``'s progress: simulated seconds out of `total_s`, shown from the first step
    (`advance` with the simulated time [s]); the bar and its clock are made then, so the
    rate and ETA are the flight's alone. `enabled` False: nothing is shown."""

    def __init__(self, total_s: float, desc: str, enabled: bool = True) -> None:
        self.total, self.desc, self.enabled = round(total_s), desc, enabled
        self.bar: tqdm | None = None
        self._shown = 0

    def advance(self, t: float) -> None:
        shown = min(round(t), self.total)
        if self.bar is None:  # the first step: everything before it was building
            self.bar = tqdm(total=self.total, initial=shown, unit="s", desc=self.desc,
                            disable=not self.enabled)  # fmt: skip
            self._shown = shown
            return
        if shown > self._shown:
            self.bar.update(shown - self._shown)
            self._shown = shown

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
