"""Processor-in-the-loop: the C controller runtime on the emulated Cortex-M7 board.

`PilController` is `SilController` over another transport: the same frames, served by the
runtime on QEMU's mps2-an500 through its UART (`codegen.pil`), not by `uuv_sil` through a
pipe. Under ``-icount shift=0`` the time the board measures around each step (a STEP
response's ``solve_us``) is its instruction count on the Cortex-M7, 1 ns each; `target`
turns those counts into the step's cycle budget: median, p99 and max per phase, the time
they would take at a real part's clock assuming one instruction per cycle (an estimate:
a Cortex-M7 issues up to two, and waits on flash and memory), and that time's share of the
phase's control period.
"""

from __future__ import annotations

from collections import defaultdict
from typing import Any

import numpy as np

from uuv_casadi.codegen.pil import NS_PER_INSTRUCTION, PilImage, qemu_command
from uuv_casadi.controller.interface import Command, ControllerLost, Measurement, Reference
from uuv_casadi.controller.sil import SilController
from uuv_casadi.formulation.phase import Phase

#: The clock of the part the budget is estimated for: an STM32H7's Cortex-M7 [Hz].
REFERENCE_CLOCK_HZ = 480e6
#: A step's round trip through the emulated UART is slow (bytes one at a time) [s].
PIL_TIMEOUT_S = 30.0


class PilController(SilController):
    """The runtime on the emulated board (`image`: `codegen.pil.pil_image`)."""

    def __init__(self, image: PilImage, phases: tuple[Phase, ...], log=None) -> None:
        super().__init__(
            image.elf, phases, timeout_s=PIL_TIMEOUT_S, log=log, command=qemu_command(image.elf)
        )
        self.image = image
        self._instructions: dict[Phase, list[int]] = defaultdict(list)

    def step(self, measurement: Measurement, reference: Reference) -> Command:
        command = super().step(measurement, reference)
        count = round(command.solve_ms * 1e6 / NS_PER_INSTRUCTION)
        self._instructions[command.phase].append(count)
        return command

    def close(self) -> None:
        """Read the stack's high-water mark before the board shuts down."""
        if self._proc.poll() is None and self.frames is not None:
            try:
                self._stack = self.stack_bytes()
            except ControllerLost:  # a lost board has no mark to give; `close` still stops it
                self._stack = None
        super().close()

    @property
    def target(self) -> dict[str, Any]:
        """The run's figures on the target (metrics.json's ``target``): instructions per
        step per phase and their budget at `REFERENCE_CLOCK_HZ`, memory, stack."""
        phases = {}
        for phase, counts in self._instructions.items():
            c = np.asarray(counts, dtype=float)
            worst_s = c.max() / REFERENCE_CLOCK_HZ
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
            }
        return {
            "board": "QEMU mps2-an500 (Cortex-M7), -icount shift=0: 1 ns per instruction",
            "reference_clock_hz": REFERENCE_CLOCK_HZ,
            "estimate": "instructions / reference clock: one instruction per cycle assumed",
            "phases": phases,
            "image_bytes": dict(self.image.sizes),
            "stack_high_water_bytes": getattr(self, "_stack", None),
        }
