# The BlueROV2 Heavy under a 0.5 kn current across the station's track (135 deg; its
# scenario's is 0.25 kn along it): 0.26 m/s, a third of its 0.72 m/s top sway speed.
schema: 2
base: ../bluerov2_docking.yaml
title: "BlueROV2 Heavy: 0.5 kn cross-current"
simulation:
  current: {direction_deg: 135, speed_kn: 0.5}
