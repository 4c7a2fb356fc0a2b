# A flight worth identifying from (docs/vehicles.md "Identify from a log"): the paper's
# docking started 60 m off and facing away, approached at 1 m/s instead of 0.2 m/s, so the
# log holds a turn on the spot (yaw, sway), a fast transit (surge at 1 m/s), the braking and
# the descent (heave) before the docking's own fine motions. (This vehicle's quadratic surge
# term stays ~1 % of its surge force below 2 m/s: X_uu is not identifiable from it.) Every speed and limit is the paper scenario's but the
# approach speed; the controller keeps the vehicle within its thrust and pitch limits.
schema: 2
base: paper_docking.yaml
simulation:
  duration_s: 400
  uuv_start: {position_m: [-40.0, -45.0, 6.0], heading_deg: 180.0}   # ~60 m off, facing away
mission:
  approach_speed_m_s: 1.0    # the paper scenario's 0.2 m/s barely uses the quadratic terms
