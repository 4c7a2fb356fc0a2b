# The BlueROV2 Heavy's 200-trial campaign (configs/bluerov2_docking.yaml's campaign:
# currents to 0.7 kn, heave, starts, noise, dropouts, misidentifications) flown against a
# plant that is not the controller's model (issue 33): every hydrodynamic coefficient drawn
# per DOF in [0.7, 1.3] x nominal, each thruster's efficiency in [0.8, 1.0], the net
# buoyancy offset by up to +-2 % of the weight (docs/campaigns.md "Model errors").
#   uuv-casadi montecarlo configs/robustness/model_error_bluerov2.yaml --controllers qlpv_mpc
schema: 2
base: ../bluerov2_docking.yaml
title: "BlueROV2 Heavy campaign, plant with model error"
campaign:
  model_error:
    added_mass: [0.7, 1.3]
    linear_damping: [0.7, 1.3]
    quadratic_damping: [0.7, 1.3]
    thruster_efficiency: [0.8, 1.0]
    net_buoyancy_pct: [-2.0, 2.0]
