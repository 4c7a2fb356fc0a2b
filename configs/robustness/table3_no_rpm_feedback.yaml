# The Table-3 campaign (configs/montecarlo_table3.yaml) with the MPC's lag states taken from
# its own prediction instead of the thrusters' rpm feedback: the ablation that shows what
# the feedback carries under model error (docs/benchmarks.md "One group at a time").
#   uuv-casadi robustness configs/robustness/table3_no_rpm_feedback.yaml --levels 0,0.9 --groups added_mass,quadratic_damping --trials 10
schema: 2
base: ../montecarlo_table3.yaml
title: "Table-3 campaign, no rpm feedback"
controllers:
  rpm_feedback: false
