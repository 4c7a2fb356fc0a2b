# The Girona 500 AUV (models/girona500.yaml: UWSim's published parameter set, five thrusters,
# roll passive) docking onto the paper's mother ship: the paper's scenario with the vehicle
# replaced. Its MPC weights, PID gains and limits follow the vehicle file (Bryson's rule);
# the only setting restated is the discretisation of its 0.2 s thruster lag. Kept out of
# configs/scenarios/ (the suite every CI run flies on seed 0), as the RexROV's: a flight is
# minutes; docs/vehicles.md gives the command that flies seeds 0-4.
schema: 2
base: paper_docking.yaml
title: Girona 500 (UWSim's set) docking
vehicle: ../models/girona500.yaml

mpc:
  phases:
    long:
      discretisation: exact   # the matrix exponential of the 5 rad/s lag, not the truncated series
    short:
      discretisation: exact
