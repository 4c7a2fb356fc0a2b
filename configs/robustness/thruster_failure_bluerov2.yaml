# The BlueROV2 Heavy's campaign (configs/bluerov2_docking.yaml's campaign: currents to
# 0.7 kn, heave, starts, noise, dropouts, misidentifications) with one of its eight
# thrusters stopped per trial (issue 33): the unit drawn among all eight, the time 0-60 s
# after the switch to the close-range phase (docs/campaigns.md "Thruster failures").
#   uuv-casadi montecarlo configs/robustness/thruster_failure_bluerov2.yaml --trials 100 --controllers qlpv_mpc
schema: 2
base: ../bluerov2_docking.yaml
title: "BlueROV2 Heavy campaign, one thruster stopped in the close-range phase"
campaign:
  thruster_failure: {kind: stop, units: all, since: short, t_s: [0, 60]}
