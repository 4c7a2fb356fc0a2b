# The paper's Table-3 campaign (configs/montecarlo_table3.yaml: 200 trials over the 20
# sea-trial currents, heave, starts, noise, dropouts, misidentifications) flown against a
# plant that is not the controller's model (issue 33): every hydrodynamic coefficient drawn
# per DOF in [0.7, 1.3] x nominal, each thruster's efficiency in [0.8, 1.0], the net
# buoyancy offset by up to +-2 % of the weight (docs/campaigns.md "Model errors").
#   uuv-casadi montecarlo configs/robustness/model_error_table3.yaml --controllers qlpv_mpc
schema: 2
base: ../montecarlo_table3.yaml
title: "Table-3 campaign, plant with model error"
campaign:
  model_error:
    added_mass: [0.7, 1.3]          # x M_A per DOF, surge .. yaw
    linear_damping: [0.7, 1.3]      # x D_L per DOF
    quadratic_damping: [0.7, 1.3]   # x the quadratic derivatives per DOF
    thruster_efficiency: [0.8, 1.0] # delivered / commanded thrust, per unit
    net_buoyancy_pct: [-2.0, 2.0]   # B - W offset [% of the weight]
