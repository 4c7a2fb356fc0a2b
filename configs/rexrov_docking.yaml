# uuv_simulator's RexROV (models/rexrov.yaml, written by `uuv-casadi model import` from its
# published description, tests/data/uuv_simulator/uuv_descriptions: the RexROV2's hull with
# eight thrusters of 2000 N) docking onto the paper's mother ship: the paper's scenario with
# the vehicle replaced. Its weights, PID gains and limits follow the vehicle file (Bryson's
# rule); the only setting restated is what its thrusters require.
schema: 2
base: paper_docking.yaml
title: RexROV (imported) docking
vehicle: ../models/rexrov.yaml

mpc:
  phases:
    long:
      discretisation: exact   # the rotor lag (20 rad/s) is too fast for the truncated series
    short:
      discretisation: exact
