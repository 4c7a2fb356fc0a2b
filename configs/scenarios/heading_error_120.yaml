# Starts 20 m off with a 120 deg heading error to port, moving at 0.5 m/s along its heading.
schema: 2
base: ../paper_docking.yaml
title: heading 120 deg off, moving 0.5 m/s
simulation:
  uuv_start: {position_m: [-15.0, -10.0, 6.0], heading_deg: -120.0, velocity_m_s: [0.5, 0.0, 0.0]}
