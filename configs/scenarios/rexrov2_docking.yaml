# uuv_simulator's RexROV2 (models/rexrov2.yaml, written by `uuv-casadi model import` from its
# published description, tests/data/rexrov2) docking onto the paper's mother ship: the paper's
# scenario with the vehicle replaced. Its weights, PID gains and limits follow the vehicle
# file (Bryson's rule); the only setting restated is what its thrusters require.
schema: 2
base: ../paper_docking.yaml
title: RexROV2 (imported) docking
vehicle: ../../models/rexrov2.yaml

mpc:
  phases:
    long:
      discretisation: exact   # the rotor lag (20 rad/s) is too fast for the truncated series
    short:
      discretisation: exact
