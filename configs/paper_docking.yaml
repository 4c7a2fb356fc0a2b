# The paper's simulation scenario (Han et al. 2025, Section 5.1; PAPER.md §8).
# Paths are relative to this file. SI units; angles in degrees where a key says _deg.
vehicle: ../models/han2025_uuv.yaml
mothership: ../models/mothership.yaml

# The proposed per-phase QLPV-MPC (PAPER.md §6-§7).
mpc:
  model: improved          # thruster lag + QLPV restoring terms (the paper's "improved model")
  restoring: sinc          # singularity-free factorisation; 'paper' = divide by u (guarded)
  phases:
    long:                  # stage 1, acoustic guidance
      dt: 0.25             # paper: t_l = 0.25 s
      hold: foh            # paper: first-order hold in the long phase
      discretisation: series   # paper's truncated series; 'exact' = matrix exponential (slower)
      horizon: 30          # paper: Np = 30
      moves: 4             # paper: Nc = 4
      output_weights: [1.0, 1.0, 1.0, 10.0, 50.0]   # x, y, z [1/m^2], theta, psi [1/rad^2]; assumed
      move_weight: 0.0007  # paper: r_w
      slack_weight: 0.01   # paper: rho
      slack_linear_weight: 10.0   # assumed: an exact-penalty term so soft limits hold when they can
      scheduling: frozen   # paper: A(p), B(p) at the measured state over the horizon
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
      constraint_stride: 3 # output constraints every 0.3 s (and at the horizon's end)
      moves: 4
      output_weights: [1.0, 1.0, 1.0, 10.0, 50.0]
      move_weight: 0.0007
      slack_weight: 0.01
      slack_linear_weight: 10.0
      scheduling: frozen
      solver: daqp
      constraints:
        thrust: true
        depth_margin_m: 0.0
        pitch_max_deg: 5   # paper: theta_max = 5 deg
        heading_error_max_deg: 5   # paper: psi_e_max = 5 deg (camera field of view)
        cone_half_angle_deg: 45    # paper: theta_c = 90 deg opening angle
        cone_apex_offset_m: 1.0    # assumed: apex 1 m ahead of the docking point
