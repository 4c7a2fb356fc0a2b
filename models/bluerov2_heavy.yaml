# The BlueROV2 Heavy (Blue Robotics; 8 x T200: four vectored horizontal thrusters at 45 deg and
# four vertical ones). Hull and hydrodynamics from von Benzon et al., "An Open-Source Benchmark
# Simulator: Control of a BlueROV2 Underwater Robot", J. Mar. Sci. Eng. 10 (2022) 1898, Table A1
# ("TA1"; it prints added mass and damping as positive magnitudes: Fossen's signs restored here).
# Thrust limits from Blue Robotics' T200 performance data (September 2019), 16 V sheet.
# SI units; body frame x forward, y starboard, z down, origin at the CG (as TA1).
schema: 2
name: bluerov2_heavy

rigid_body:
  mass_kg: 13.5                         # TA1
  inertia_kg_m2: [0.26, 0.23, 0.37]     # TA1 (about the CG; no products of inertia given)
  length_m: 0.457                       # Blue Robotics: 457 x 575 x 254 mm
  diameter_m: 0.254                     # assumed: the frame's height
  cg_m: [0.0, 0.0, 0.0]                 # TA1: the origin

hydrostatics:
  net_buoyancy_N: 2.31                  # TA1's displaced volume 0.0134 m^3 in sea water:
                                        # B = 1025 * 9.82 * 0.0134 = 134.88 N, W = 132.57 N
  cb_m: [0.0, 0.0, -0.01]               # TA1: the CB 1 cm above the CG (restoring ~1.35 N m)
  gravity_m_s2: 9.82                    # TA1
  water_density_kg_m3: 1025             # assumed: sea water (TA1 uses 1000, fresh)

added_mass:                             # [kg, kg m^2]
  X_udot: -6.36                         # TA1
  Y_vdot: -7.12                         # TA1
  Z_wdot: -18.68                        # TA1
  K_pdot: -0.189                        # TA1 (one transcription has 0.1858)
  M_qdot: -0.135                        # TA1
  N_rdot: -0.222                        # TA1

linear_damping:                         # [N s/m, N m s/rad]
  X_u: -13.7                            # TA1
  Y_v: 0.0                              # TA1
  Z_w: -33.0                            # TA1
  K_p: 0.0                              # TA1
  M_q: -0.8                             # TA1
  N_r: 0.0                              # TA1

quadratic_damping:                      # [kg/m, kg m^2/rad^2]
  X_uu: -141.0                          # TA1
  Y_vv: -217.0                          # TA1
  Z_ww: -190.0                          # TA1
  K_pp: -1.19                           # TA1
  M_qq: -0.47                           # TA1
  N_rr: -1.5                            # TA1

# Every DOF: the eight thrusters' allocation has rank 6 (and passive roll would capsize it).
controlled_dofs: [surge, sway, heave, roll, pitch, yaw]

thrusters:
  rated_rpm: 3500                       # assumed: T200 near full throttle at 16 V; only the
                                        # thrust-rpm map's scale, the limits below are in N
  lag:                                  # assumed: a second-order fit (omega_n 30 rad/s,
    gain: 900.0                         # zeta 0.9, DC gain 1) slower than TA1's third-order
    a1: 54.0                            # model (63 % in ~20 ms) so the 0.02 s RK4 plant step
    a0: 900.0                           # resolves it; still 5x faster than a 0.1 s control period
  # Positions TA1 (mirrored exactly). Direction: each unit's strong (forward) thrust, the
  # ArduSub-positive one, the negative of TA1's sign convention (assumed, after Blue Robotics'
  # remark that the front pair faces backwards); T200 at 16 V: 51.5 N forward, 39.9 N reverse.
  units:
    - {name: T1, position_m: [0.156, 0.111, 0.085], direction: [-0.7071067811865476, 0.7071067811865476, 0.0], forward_max_N: 51.5, reverse_max_N: 39.9}
    - {name: T2, position_m: [0.156, -0.111, 0.085], direction: [-0.7071067811865476, -0.7071067811865476, 0.0], forward_max_N: 51.5, reverse_max_N: 39.9}
    - {name: T3, position_m: [-0.156, 0.111, 0.085], direction: [0.7071067811865476, 0.7071067811865476, 0.0], forward_max_N: 51.5, reverse_max_N: 39.9}
    - {name: T4, position_m: [-0.156, -0.111, 0.085], direction: [0.7071067811865476, -0.7071067811865476, 0.0], forward_max_N: 51.5, reverse_max_N: 39.9}
    - {name: T5, position_m: [0.120, 0.218, 0.0], direction: [0.0, 0.0, 1.0], forward_max_N: 51.5, reverse_max_N: 39.9}
    - {name: T6, position_m: [0.120, -0.218, 0.0], direction: [0.0, 0.0, 1.0], forward_max_N: 51.5, reverse_max_N: 39.9}
    - {name: T7, position_m: [-0.120, 0.218, 0.0], direction: [0.0, 0.0, 1.0], forward_max_N: 51.5, reverse_max_N: 39.9}
    - {name: T8, position_m: [-0.120, -0.218, 0.0], direction: [0.0, 0.0, 1.0], forward_max_N: 51.5, reverse_max_N: 39.9}

docking:
  rod_tip_m: [0.0, 0.0, 0.2]            # assumed: a short rod under the skid (hull bottom 0.13 m)
  camera_m: [0.1, 0.0, 0.13]            # assumed: a downward camera 0.1 m ahead of the rod
