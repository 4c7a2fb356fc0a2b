# No USBL fix for 60 s during the acoustic approach (20 s is the guidance-loss limit): the UUV
# searches above the extrapolated ship estimate (ACQUIRE) until the fixes return.
schema: 2
base: ../paper_docking.yaml
title: 60 s acoustic outage on the approach
simulation:
  uuv_start: {position_m: [-25.0, 5.0, 6.0], heading_deg: 0.0}
sensors:
  usbl: {outages_s: [[30.0, 90.0]]}
