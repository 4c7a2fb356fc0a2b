# The six-thruster BlueROV2 (models/bluerov2.yaml: roll commanded, pitch passive and
# predicted) on the BlueROV2 Heavy's docking (bluerov2_docking.yaml): the same station,
# current, guidance and tuning; only the vehicle differs.
schema: 2
base: bluerov2_docking.yaml
title: BlueROV2 (6 thrusters) docking
vehicle: ../models/bluerov2.yaml
