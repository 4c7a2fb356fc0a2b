# A second published parameter set for the BlueROV2 Heavy's plant (issue 33's cross-model
# case): models/bluerov2_heavy.yaml (von Benzon et al. 2022, Table A1: the controller's model)
# with its added mass and damping replaced by Wu (2018), "6-DoF Modelling and Control of a
# Remotely Operated Vehicle", M.Eng. thesis, Flinders University, Tables 5.1-5.3 (identified on
# a BlueROV2-class frame; as models/bluerov2.yaml). The rigid body, hydrostatics, thrusters
# and docking hardware are the Heavy's: only the hydrodynamic coefficients differ. Wu's linear
# damping is 0.09-0.3 x TA1's where TA1 states one (non-zero where TA1 has none), its
# quadratic 0.10-0.19 x in surge, sway and heave and 1.0-3.3 x in rotation; added mass
# 0.54-1.8 x: the two published sets disagree by up to 10x.
# Flown as the plant by configs/robustness/bluerov2_cross_model.yaml, never as a model.
schema: 2
name: bluerov2_heavy_wu2018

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
  X_udot: -5.5                          # Wu 2018
  Y_vdot: -12.7                         # Wu 2018
  Z_wdot: -14.57                        # Wu 2018
  K_pdot: -0.12                         # Wu 2018
  M_qdot: -0.12                         # Wu 2018
  N_rdot: -0.12                         # Wu 2018

linear_damping:                         # [N s/m, N m s/rad]
  X_u: -4.03                            # Wu 2018
  Y_v: -6.22                            # Wu 2018
  Z_w: -5.18                            # Wu 2018
  K_p: -0.07                            # Wu 2018
  M_q: -0.07                            # Wu 2018
  N_r: -0.07                            # Wu 2018

quadratic_damping:                      # [kg/m, kg m^2/rad^2]
  X_uu: -18.18                          # Wu 2018
  Y_vv: -21.66                          # Wu 2018
  Z_ww: -36.99                          # Wu 2018
  K_pp: -1.55                           # Wu 2018
  M_qq: -1.55                           # Wu 2018
  N_rr: -1.55                           # Wu 2018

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
