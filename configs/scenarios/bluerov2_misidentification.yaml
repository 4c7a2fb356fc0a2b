# The BlueROV2 Heavy's camera locks onto the wrong object: 0.6 m misidentifications (the
# paper vehicle's 3 m scaled to the station, ~1/5) lasting 2 s, about every 10 s.
schema: 2
base: ../bluerov2_docking.yaml
title: "BlueROV2 Heavy: camera misidentifications, 0.6 m for 2 s at 0.1 Hz"
sensors:
  optical: {outlier_rate_hz: 0.1, outlier_size_m: 0.6, outlier_duration_s: 2.0}
