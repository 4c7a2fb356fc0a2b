# The camera locks onto the wrong object: 3 m misidentifications lasting 2 s, about every 10 s.
schema: 2
base: ../paper_docking.yaml
title: camera misidentifications, 3 m for 2 s at 0.1 Hz
sensors:
  optical: {outlier_rate_hz: 0.1, outlier_size_m: 3.0, outlier_duration_s: 2.0}
