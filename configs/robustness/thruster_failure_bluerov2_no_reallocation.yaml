# configs/robustness/thruster_failure_bluerov2.yaml with the onboard thruster-health
# detector off: the failed unit is never detected and the nominal allocation is flown to
# the end (the "without reconfiguration" half of issue 33's thruster-failure case).
#   uuv-casadi montecarlo configs/robustness/thruster_failure_bluerov2_no_reallocation.yaml --trials 100 --controllers qlpv_mpc
schema: 2
base: thruster_failure_bluerov2.yaml
title: "BlueROV2 Heavy campaign, one thruster stopped, no re-allocation"
controllers:
  fault_detection: {enabled: false}
