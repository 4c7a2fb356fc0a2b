# Slow acoustics: 3 s of USBL processing latency on top of the travel time, half the fixes lost.
schema: 2
base: ../paper_docking.yaml
title: 3 s USBL latency, 50 % dropouts
sensors:
  usbl: {processing_latency_s: 3.0, dropout_prob: 0.5}
