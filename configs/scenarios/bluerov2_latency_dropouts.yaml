# The BlueROV2 Heavy with slow acoustics: 3 s of USBL processing latency on top of the
# travel time, half the fixes lost (the paper vehicle's latency_dropouts.yaml: a property
# of the sensor, not of the vehicle's size).
schema: 2
base: ../bluerov2_docking.yaml
title: "BlueROV2 Heavy: 3 s USBL latency, 50 % dropouts"
sensors:
  usbl: {processing_latency_s: 3.0, dropout_prob: 0.5}
