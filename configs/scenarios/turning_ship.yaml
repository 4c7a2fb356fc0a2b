# The mother ship drifts with a 0.5 kn current, makes 0.25 m/s through the water and turns at
# 0.3 deg/s (a full circle in 20 min), heaving like the paper's ship.
schema: 2
base: ../paper_docking.yaml
title: ship turning 0.3 deg/s at 0.25 m/s through the water
simulation:
  current: {direction_deg: 45, speed_kn: 0.5}
  mothership_motion:
    kind: drifting
    prescribed: null
    drifting: {start_m: [5.0, 5.0], heading_deg: 0.0, speed_m_s: 0.25, turn_rate_deg_s: 0.3}
