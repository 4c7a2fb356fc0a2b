# A 1 kn current across the ship's track (135 deg; the paper's is 0.5 kn along it, 45 deg).
schema: 2
base: ../paper_docking.yaml
title: 1 kn cross-current
simulation:
  current: {direction_deg: 135, speed_kn: 1.0}
