# The Table-3 campaign (configs/montecarlo_table3.yaml) with the MPC's disturbance estimate
# (the low-passed one-step residual) made 100x slower than the scenario's (gain 0.001
# instead of 0.1 per step: a time constant of ~100 s in the close-range phase, so it barely
# follows a model error): the ablation that shows what the estimate carries under model
# error (docs/benchmarks.md "One group at a time").
#   uuv-casadi robustness configs/robustness/table3_slow_disturbance_estimate.yaml --levels 0,0.9 --groups added_mass,quadratic_damping --trials 10
schema: 2
base: ../montecarlo_table3.yaml
title: "Table-3 campaign, disturbance estimate 100x slower"
mpc:
  phases:
    long: {disturbance_gain: 0.001}
    short: {disturbance_gain: 0.001}
