# Starts 7 m below the mother ship's depth and 10 m off it: deeper than the USBL transponder,
# so no acoustic fix arrives until the UUV climbs (the ACQUIRE stage).
schema: 2
base: ../paper_docking.yaml
title: 7 m below the ship, no acoustic coverage
simulation:
  uuv_start: {position_m: [-2.0, -2.0, 20.0], heading_deg: 0.0}
