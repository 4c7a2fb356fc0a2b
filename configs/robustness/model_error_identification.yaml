# The Table-3 model-error campaign (model_error_table3.yaml: every hydrodynamic coefficient
# x [0.7, 1.3] per DOF, thruster efficiency x [0.8, 1.0], B - W +-2 % of the weight) drawn
# around the vehicle that configs/identification_noisy.yaml flies (the truth the
# identification is checked against: M_A x 1.2, D_L x 1.3, quadratic x 0.8, B - W + 1 %,
# the CB 2 cm forward and 1 cm up, thrust x 0.9) instead of around the vehicle file. As
# shipped the controller is the nominal vehicle file's; scripts/identified_campaign.py flies
# the same trials with the controller rebuilt from the file `uuv-casadi identify` wrote
# (docs/vehicle-from-description-or-log.md).
#   uuv-casadi montecarlo configs/robustness/model_error_identification.yaml --controllers qlpv_mpc
schema: 2
base: model_error_table3.yaml
title: "Table-3 campaign around the identification check's truth"
plant:                       # the truth of configs/identification_noisy.yaml
  vehicle: ../../models/han2025_uuv.yaml
  added_mass_scale: 1.2
  linear_damping_scale: 1.3
  quadratic_damping_scale: 0.8
  net_buoyancy_pct: 1.0
  cb_offset_m: [0.02, 0.0, -0.01]
  thrusters: {efficiency: 0.9}
