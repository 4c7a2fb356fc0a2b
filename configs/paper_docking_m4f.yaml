# The paper scenario for a Cortex-M4F-class part: the export, the C runtime and DAQP in
# single precision (casadi_real float), the firmware and `--controller pil` on QEMU's
# mps2-an386 (a Cortex-M4 with the FPv4-SP FPU). Everything else is paper_docking.yaml's.
# The clock is an STM32F4's (168 MHz; assumed: any Cortex-M4F part's clock goes here).
schema: 2
base: paper_docking.yaml
title: paper scenario, single precision on a Cortex-M4F
target:
  name: cortex-m4f
  clock_hz: 168000000.0
  precision: single
  board: mps2-an386
