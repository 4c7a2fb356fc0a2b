"""Processor-in-the-loop: the C controller runtime on the emulated Cortex-M7 board.

`PilController` is `SilController` over another transport: the same frames, served by the
runtime on QEMU's mps2-an500 through its UART (`codegen.pil_image`), not by `uuv_sil` through a
pipe. Under ``-icount shift=0`` the time the board measures around each step (a STEP
response's ``solve_us``) is its instruction count on the Cortex-M7, 1 ns each; `target`
turns those counts into the step's cycle budget: median, p99 and max per phase, the time
they would take at a real part's clock assuming one instruction per cycle (an estimate:
a Cortex-M7 issues up to two, and waits on flash and memory), and that time's share of the
phase's control period.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from uuv_casadi.codegen.pil_image import NS_PER_INSTRUCTION, PilImage, qemu_command
from uuv_casadi.controller.interface import Command, ControllerLost, Measurement, Reference
from uuv_casadi.controller.sil import RuntimeContract, SilController
from uuv_casadi.formulation.phase import Phase

#: The clock of the part the budget is estimated for: an STM32H7's Cortex-M7 [Hz].
REFERENCE_CLOCK_HZ = 480e6
#: A step's round trip through the emulated UART is slow (bytes one at a time) [s].
PIL_TIMEOUT_S = 30.0


class PilController(SilController):
    """The runtime on the emulated board (`image`: `codegen.pil_image.pil_image`);
    `iteration_limits`: the most DAQP iterations a step of each phase runs
    (`generate.step_iteration_limit`), where `target` bounds the worst case; `contract`
    and `log` as for `SilController`."""

    def __init__(
        self,
        image: PilImage,
        phases: tuple[Phase, ...],
        iteration_limits: dict[Phase, int],
        log: Path | None = None,
        contract: RuntimeContract | None = None,
        clock_hz: float = REFERENCE_CLOCK_HZ,
    ) -> None:
        super().__init__(
            image.elf, phases, timeout_s=PIL_TIMEOUT_S, log=log,
            command=qemu_command(image.elf, image.board), contract=contract,
        )  # fmt: skip
        self.image = image
        self.clock_hz = clock_hz  # the part's clock the budget is estimated at [Hz]
        self.iteration_limits = iteration_limits
        self._counts: dict[Phase, list[tuple[int, float]]] = defaultdict(list)
        self._stack: int | None = None  # read by `close`

    def step(self, measurement: Measurement, reference: Reference) -> Command:
        command = super().step(measurement, reference)
        count = round(command.solve_ms * 1e6 / NS_PER_INSTRUCTION)
        self._counts[command.phase].append((count, command.qp_iterations))
        return command

    def close(self) -> None:
        """Read the stack's high-water mark before the board shuts down."""
        if self._proc.poll() is None and self.frames is not None:
            try:
                self._stack = self.stack_bytes()
            except ControllerLost:  # a lost board has no mark to give; `close` still stops it
                self._stack = None
        super().close()

    def _bound(self, counts: np.ndarray, iterations: np.ndarray, limit: int, period: float) -> dict:
        """The worst case at the step's iteration limit: the run's instructions fitted
        linearly in DAQP's iterations (least squares; the step around DAQP costs the same
        every time), extrapolated to `limit`. Empty if the run did not vary its iterations."""
        known = np.isfinite(iterations)
        if len(np.unique(iterations[known])) < 2:
            return {}
        per_iteration, fixed = np.polyfit(iterations[known], counts[known], 1)
        worst = fixed + per_iteration * limit
        return {
            "instructions_per_iteration": float(per_iteration),
            "instructions_without_iterations": float(fixed),
            "iteration_limit": int(limit),
            "worst_case_instructions": float(worst),
            "worst_case_share_of_period": float(worst / self.clock_hz / period),
        }

    @property
    def target(self) -> dict[str, Any]:
        """The run's figures on the target (metrics.json's ``target``): instructions per
        step per phase and their budget at `REFERENCE_CLOCK_HZ`, memory, stack."""
        phases, spec = {}, self.image.board.spec
        for phase, steps in self._counts.items():
            c, iterations = np.asarray(steps, dtype=float).T
            worst_s = c.max() / self.clock_hz
            period = self.phase_specs[phase].dt
            phases[phase.value] = {
                "steps": int(c.size),
                "instructions": {
                    "median": float(np.median(c)),
                    "p99": float(np.percentile(c, 99)),
                    "max": float(c.max()),
                },
                "max_ms_at_reference_clock": float(worst_s * 1e3),
                "max_share_of_period": float(worst_s / period),
                **self._bound(c, iterations, self.iteration_limits[phase], period),
            }
        return {
            "board": f"QEMU {spec.machine} ({spec.cpu}), -icount shift=0: 1 ns per instruction",
            "precision": self.image.precision.value,
            "reference_clock_hz": self.clock_hz,
            "estimate": "instructions / reference clock: one instruction per cycle assumed",
            "phases": phases,
            "image_bytes": dict(self.image.sizes),
            "stack_high_water_bytes": self._stack,
        }
