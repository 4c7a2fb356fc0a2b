# Starts 120 m astern of the mother ship (which heads north, 0 deg): a long acoustic approach.
schema: 2
base: ../paper_docking.yaml
title: 120 m astern of the ship
simulation:
  uuv_start: {position_m: [-115.0, 5.0, 6.0], heading_deg: 0.0}
