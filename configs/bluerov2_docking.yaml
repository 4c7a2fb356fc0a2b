# The BlueROV2 Heavy (models/bluerov2_heavy.yaml) docking onto a slowly moving, heaving
# station (models/bluerov2_station.yaml) under a current, with USBL and camera guidance
# scaled to its size: the paper's scenario (paper_docking.yaml) with every number that
# belongs to the vehicle or the station restated here. Values marked "assumed" are ours.
schema: 2
base: paper_docking.yaml
title: BlueROV2 Heavy docking
vehicle: ../models/bluerov2_heavy.yaml
mothership: ../models/bluerov2_station.yaml

mpc:
  model: improved
  restoring: sinc
  phases:
    long:
      dt: 0.25
      hold: foh
      discretisation: exact   # the T200 lag (30 rad/s) is too fast for the truncated series
      horizon: 40             # assumed: 10 s, several of the vehicle's ~1.5 s time constants
      constraint_stride: 4
      moves: 4
      # Bryson's rule with its defaults (docs/mpc.md "Weights"): the weights follow this
      # vehicle's thrusters; `uuv-casadi check` prints the numbers they resolve to
      weights: {kind: bryson}
      constraints:
        thrust: true
        depth_margin_m: 0.0
        pitch_max_deg: 5
        roll_max_deg: 5
    short:
      dt: 0.1
      hold: zoh
      discretisation: exact
      horizon: 40             # assumed: 4 s
      constraint_stride: 5
      moves: 4
      weights: {kind: bryson}
      constraints:
        thrust: true
        depth_margin_m: 0.0
        pitch_max_deg: 5
        roll_max_deg: 5
        heading_error_max_deg: 5
        cone_half_angle_deg: 45
        cone_apex_offset_m: 0.2   # assumed: the paper's 1 m scaled to the station

simulation:
  duration_s: 400
  plant_step_s: 0.01          # assumed: resolves the 30 rad/s thruster lag
  uuv_start: {position_m: [0.0, 0.0, 2.0], heading_deg: 0.0}   # assumed: 4 m from the station
  current: {direction_deg: 45, speed_kn: 0.25}   # assumed: half the paper's current
  mothership_motion:
    kind: prescribed          # assumed: 2 cm/s along x, heaving 0.2 m with a 63 s period
    prescribed:
      x: "3 + 0.02*t"
      y: "2"
      z: "5 - 0.2*sin(0.1*t)"
      psi: "radians(0.05*t)"

sensors:                      # assumed: the paper's scaled to a 0.5 m vehicle
  usbl: {rate_hz: 1.0, noise_base_m: 0.03, noise_per_m: 0.005, dropout_prob: 0.05}
  optical: {rate_hz: 5.0, max_range_m: 3.0, noise_m: 0.005, outlier_rate_hz: 0.0}

estimator:
  # the 5 mm camera is finer than the 2 cm navigation its fixes reach the earth frame
  # through: without this the filter trusts them 4x too much and its gate rejects most
  navigation_in_fix_noise: true
  init_vel_sigma_m_s: 0.05    # assumed: the station moves at <= 0.03 m/s (2 cm/s drift and heave)

mission:                      # assumed: the paper's geometry scaled to the station (~1/5)
  switch_xy_threshold_m: 0.3
  hover_offset_m: 0.5
  descent_band_m: 0.6
  final_threshold_m: 0.15
  align_tolerance_m: 0.1
  success_xy_m: 0.05
  descent_rate_m_s: 0.02
  press_offset_m: -0.05
  press_hysteresis_m: 0.05
  band_hysteresis_m: 0.08
  long_range_offset_m: 1.5
  approach_speed_m_s: 0.2
  approach_time_constant_s: 5.0
  acquire_min_depth_m: 0.5
  ms_vertical_speed_deadband_m_s: 0.005   # a quarter of the station's 0.02 m/s heave rate
  acquire_climb_rate_m_s: 0.2  # as the approach speed

metrics:                      # assumed: scored like the paper's, the band at its criterion
  position_m: 0.05            # = mission.success_xy_m
  heading_deg: 2.0
  terminal_window_s: 30.0     # about the final descent (0.6 m band at 0.02 m/s)

controllers:
  qlpv_backend: casadi
  pid:                        # the paper's baseline with gains derived from this vehicle
    dt: 0.1                   # (controller/pid.py: pole placement at the bandwidth its
    x: vehicle                # thruster lag and dt allow; `uuv-casadi check` prints them),
    y: vehicle                # not the paper's, which paper_docking.yaml states
    z: vehicle
    phi: vehicle
    theta: vehicle
    psi: vehicle
    max_force: vehicle        # the vehicle's largest forces through its allocation
    integral_limit: 10

# What varies per trial (uuv-casadi montecarlo; uuv_casadi/scenario/sampling.py): the
# paper's Table-3 campaign scaled to this vehicle and station. Currents in any direction up
# to 0.7 kn = 0.36 m/s, half its 0.72 m/s top sway speed at full thrust (model show): with
# the station's 2 cm/s and the 0.2 m/s approach, what its thrusters hold with a margin.
campaign:
  seed: 2025
  trials: 200
  current: {direction_deg: [0.0, 360.0], speed_kn: [0.0, 0.7]}
  mothership_heave:           # depth = 5 - A sin(2 pi t / T + phase) [m]
    mean_depth_m: 5.0         # the station's (bluerov2_station.yaml motion above)
    amplitude_m: [0.1, 0.3]   # assumed: around the scenario's 0.2 m
    period_s: [40.0, 90.0]    # assumed: around the scenario's 63 s
    phase_rad: [0.0, 6.2832]
  uuv_start_offset:           # added to simulation.uuv_start (0, 0, 2 m, heading 0 deg)
    x_m: [-0.6, 0.6]          # the paper's +-3 m scaled to the station (~1/5)
    y_m: [-0.6, 0.6]
    depth_m: [-0.2, 0.2]
    heading_deg: [-30.0, 30.0]
  noise_scale: {usbl: [0.5, 2.0], optical: [0.5, 2.0], navigation: [0.5, 2.0]}
  usbl_dropout_prob: [0.05, 0.3]
  optical_faults:             # misidentified objects, the paper's sizes scaled (~1/5)
    rate_hz: [0.005, 0.02]
    size_m: [0.2, 0.8]
    duration_s: [0.5, 2.0]
