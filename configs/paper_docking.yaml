# The paper's simulation scenario (Han et al. 2025, Section 5.1; docs/paper.md §8).
# Paths are relative to this file. SI units; angles in degrees where a key says _deg.
schema: 2
vehicle: ../models/han2025_uuv.yaml
mothership: ../models/mothership.yaml

# The proposed per-phase QLPV-MPC (docs/paper.md §6-§7).
mpc:
  model: improved          # thruster lag + QLPV restoring terms (the paper's "improved model")
  restoring: sinc          # singularity-free factorisation; 'paper' = divide by u (guarded)
  phases:
    long:                  # stage 1, acoustic guidance
      dt: 0.25             # paper: t_l = 0.25 s
      hold: foh            # paper: first-order hold in the long phase
      discretisation: series   # paper's truncated series; 'exact' = matrix exponential (slower)
      # Deviation from the paper's Np = 30 (7.5 s): with the thruster lag's 7 s settling the
      # braking at the end of the approach overshot (y 1.2 m, heading 10 deg in our runs);
      # 60 steps (15 s) plan the deceleration (scripts/horizon_study.py for the short phase).
      horizon: 60
      constraint_stride: 3 # output constraints every 0.75 s and at the horizon's end (a third
                           # of the QP rows; the paper run is unchanged to 1e-12, docs/mpc.md)
      moves: 4             # paper: Nc = 4
      weights:             # the paper's numbers (raw; their reading by Bryson's rule and the
        kind: raw          # scaled form other vehicles start from: docs/mpc.md "Weights")
        raw:
          outputs: [1.0, 1.0, 1.0, 10.0, 50.0]   # x, y, z [1/m^2], theta, psi [1/rad^2]; assumed
          move: 0.0007     # paper: r_w, on every input [1/N^2, 1/(N m)^2]
      slack_weight: 0.01   # paper: rho
      slack_linear_weight: 10.0   # assumed: an exact-penalty term so soft limits hold when they can
      scheduling: frozen   # paper: A(p), B(p) at the measured state over the horizon
      disturbance_gain: 0.1   # beyond the paper (1.0): low-pass the one-step residual, see docs/mpc.md
      solver: daqp
      constraints:
        thrust: true       # paper: |T_i| <= tau_max = 600 N (hard here)
        depth_margin_m: 0.0   # stay above the depth limit the mission passes in
        pitch_max_deg: 5   # paper: theta_max = 5 deg
    short:                 # stage 2, optical guidance
      dt: 0.1              # paper: t_s = 0.1 s
      hold: zoh            # paper: zero-order hold in the short phase
      discretisation: series
      # Deviation from the paper's Np = 30: 30 x 0.1 s = 3 s is shorter than the thruster
      # lag's 7 s settling, and the closed loop diverged in yaw in our tracking run
      # (scripts/horizon_study.py); 60 steps (6 s) track to millimetres.
      horizon: 60
      constraint_stride: 5 # output constraints every 0.5 s (and at the horizon's end)
      moves: 4
      weights:
        kind: raw
        raw: {outputs: [1.0, 1.0, 1.0, 10.0, 50.0], move: 0.0007}
      slack_weight: 0.01
      slack_linear_weight: 10.0
      scheduling: frozen
      disturbance_gain: 0.1
      solver: daqp
      constraints:
        thrust: true
        depth_margin_m: 0.0
        pitch_max_deg: 5   # paper: theta_max = 5 deg
        heading_error_max_deg: 5   # paper: psi_e_max = 5 deg (camera field of view)
        cone_half_angle_deg: 45    # paper: theta_c = 90 deg opening angle
        cone_apex_offset_m: 1.0    # assumed: apex 1 m ahead of the docking point

# The simulated mission (docs/paper.md §8). Defaults not given by the paper are marked "assumed".
simulation:
  duration_s: 1200           # paper: 1200 s simulated
  plant_step_s: 0.02         # assumed: RK4 step of the 6-DOF plant with per-thruster lag
  sensor_tick_s: 0.05        # sensors and estimator run every 50 ms
  seed: 0
  uuv_start: {position_m: [0.0, 0.0, 6.0], heading_deg: 0.0}   # paper: at rest, 6 m depth
  current: {direction_deg: 45, speed_kn: 0.5}   # paper: 0.5 kn "downstream" (assumed 45 deg:
                                                # the mother ship's direction of travel)
  mothership_motion:
    kind: prescribed         # docs/paper.md §8, signs restored; psi in radians via radians()
    prescribed:
      x: "5 + 0.0082*t + 0.000006*t**2"
      y: "5 + 0.0082*t + 0.000006*t**2"
      z: "12 - sin(0.008*t + 300)"      # depth [m]: 13 m at t = 0 (sin(300 rad) = -0.9998)
      psi: "radians(0.23*t)"

sensors:                     # assumed values throughout; the paper gives only the rates
  usbl: {rate_hz: 1.0, noise_base_m: 0.1, noise_per_m: 0.005, dropout_prob: 0.05}
  optical: {rate_hz: 5.0, max_range_m: 15.0, noise_m: 0.03,   # 40 deg half-angle (default)
            outlier_rate_hz: 0.0}
  navigation: {position_noise_m: 0.02, depth_noise_m: 0.01, velocity_noise_m_s: 0.005,
               attitude_noise_deg: 0.02, rate_noise_deg_s: 0.01}   # INS/DVL-grade, white

estimator:
  gating: true               # false reproduces the paper (no outlier rejection)
  gate_sigma: 4.0
  process_noise_acc: 0.002   # assumed: the mother ship accelerates slowly (m/s^2)
  reacquire_after: 15        # > the longest misidentification (2 s at 5 Hz)

# Every length and speed of the docking strategy (the code defaults, stated: they belong to
# this vehicle's and mother ship's size); times and confidences: the code defaults
# (uuv_casadi/mission/state_machine.py, docs/mission.md).
mission:
  switch_xy_threshold_m: 1.0 # assumed: switch to close range within 1 m (paper: "thresholds")
  approach_speed_m_s: 0.2    # beyond the paper: reference governor on the initial approach
  long_range_offset_m: 5.0   # assumed: stage 1 tracks 5 m above the fork (start ~7 m above)
  hover_offset_m: 2.0        # assumed: the approach aligns 2 m above the fork
  descent_band_m: 2.5        # assumed: hover / follow within 2.5 m of the fork
  band_hysteresis_m: 0.3     # assumed: the band is left upwards only 0.3 m above its edge
  final_threshold_m: 0.6     # assumed: press down below 0.6 m
  press_hysteresis_m: 0.2    # assumed
  press_offset_m: -0.2       # assumed: the reference 0.2 m below the fork mouth when pressing
  descent_rate_m_s: 0.05     # assumed
  align_tolerance_m: 0.5     # assumed: horizontal error to descend or press
  success_xy_m: 0.5          # paper: longitudinal and lateral errors < 0.5 m
  ms_vertical_speed_deadband_m_s: 0.005   # assumed: below the ship's 0.008 m/s heave rate
  acquire_climb_rate_m_s: 0.2   # assumed: climb towards acoustic coverage
  acquire_min_depth_m: 1.0   # assumed

# How a run is scored (metrics.json; docs/mission.md "Metrics"): the paper states no band.
metrics:
  position_m: 0.5            # assumed: the paper's docking criterion
  heading_deg: 2.0           # assumed
  terminal_window_s: 30.0    # assumed: the last 30 s before docking contact

controllers:
  default: qlpv_mpc
  qlpv_backend: c            # generated C, compiled on demand into build/solvers
  pid:                       # the paper's gains (docs/paper.md §8), discrete: P, I per step, D on
    dt: 0.1                  # the first difference (controller/pid.py); left out: derived
    x: {p: 80.0, i: 0.001, d: 4000.0}
    y: {p: 180.0, i: 0.001, d: 2000.0}
    z: {p: 100.0, i: 0.001, d: 10000.0}
    theta: {p: 100000.0, i: 8.0, d: 800000.0}
    psi: {p: 100000.0, i: 4.5, d: 800000.0}
    # the vehicle's largest force / moment per DOF through the allocation (uuv-casadi model
    # show), so that saturation keeps the commanded direction instead of clipping thrusters;
    # as the 2026-12-14 table was measured (`max_force: vehicle` derives them: 1105.3 in heave)
    max_force: [1200, 1110, 1105, 2100, 2220]
    integral_limit: 500      # assumed anti-windup [N, N m]
