# The cross-model case (issue 33): the BlueROV2 Heavy's controller, built from
# models/bluerov2_heavy.yaml (von Benzon et al. 2022), flying a plant with another published
# set of the same hull's hydrodynamics (Wu 2018: models/bluerov2_heavy_wu2018.yaml; its
# damping is up to 10x lower). Everything else is configs/bluerov2_docking.yaml's.
#   uuv-casadi run configs/robustness/bluerov2_cross_model.yaml
schema: 2
base: ../bluerov2_docking.yaml
title: "BlueROV2 Heavy controller, Wu (2018) hydrodynamics in the plant"
plant:
  vehicle: ../../models/bluerov2_heavy_wu2018.yaml
