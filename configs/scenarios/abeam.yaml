# Starts 80 m off the ship's port side, heading along the ship: the approach is sideways.
schema: 2
base: ../paper_docking.yaml
title: 80 m abeam, port side
simulation:
  uuv_start: {position_m: [5.0, -75.0, 6.0], heading_deg: 0.0}
