# Starts pointing away from the ship (180 deg heading error): the UUV turns round first.
schema: 2
base: ../paper_docking.yaml
title: heading 180 deg off
simulation:
  uuv_start: {position_m: [0.0, 0.0, 6.0], heading_deg: 180.0}
