# The standard BlueROV2 (Blue Robotics; 6 x T200: four vectored horizontal thrusters at 45 deg,
# two vertical ones side by side). Its two vertical thrusters sit on the y axis, so it commands
# roll but not pitch: pitch is passive, predicted by the MPC from the 6-DOF equations.
# No validated parameter set exists for this layout: the hull and hydrodynamics are Wu (2018),
# "6-DoF Modelling and Control of a Remotely Operated Vehicle", M.Eng. thesis, Flinders
# University, Tables 5.1-5.3 (as used by OsloMet-OceanLab/BlueROV2, BlueRov_m_script.m), a
# BlueROV2-class vehicle; the thruster positions are the Blue Robotics CAD's (the Gazebo models
# of clydemcqueen/bluerov2_ignition, converted to x forward, y starboard, z down).
# Thrust limits from Blue Robotics' T200 performance data (September 2019), 16 V sheet.
schema: 2
name: bluerov2

rigid_body:
  mass_kg: 11.5                         # Wu 2018
  inertia_kg_m2: [0.16, 0.16, 0.16]     # Wu 2018
  length_m: 0.457                       # Blue Robotics: 457 x 338 x 254 mm
  diameter_m: 0.254                     # assumed: the frame's height
  cg_m: [0.0, 0.0, 0.02]                # Wu 2018: the CG 2 cm below the origin (the CB)

hydrostatics:
  net_buoyancy_N: 2.0                   # Wu 2018: W = 112.8 N, B = 114.8 N
  cb_m: [0.0, 0.0, 0.0]                 # Wu 2018: the origin
  gravity_m_s2: 9.81                    # Wu 2018 (W = 11.5 * 9.81)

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

# controlled_dofs left to the default: the rows the thrusters act on (surge, sway, heave, roll,
# yaw; rank 5). Pitch is passive and kept in the prediction model:
predicted_dofs: [pitch]

thrusters:
  rated_rpm: 3500                       # assumed: as models/bluerov2_heavy.yaml
  lag: {gain: 900.0, a1: 54.0, a0: 900.0}   # assumed: as models/bluerov2_heavy.yaml
  # Direction: each unit's strong (forward) thrust, ArduSub's positive (assumed, as the Heavy).
  units:
    - {name: T1, position_m: [0.14, 0.092, 0.0], direction: [-0.7071067811865476, 0.7071067811865476, 0.0], forward_max_N: 51.5, reverse_max_N: 39.9}
    - {name: T2, position_m: [0.14, -0.092, 0.0], direction: [-0.7071067811865476, -0.7071067811865476, 0.0], forward_max_N: 51.5, reverse_max_N: 39.9}
    - {name: T3, position_m: [-0.15, 0.092, 0.0], direction: [0.7071067811865476, 0.7071067811865476, 0.0], forward_max_N: 51.5, reverse_max_N: 39.9}
    - {name: T4, position_m: [-0.15, -0.092, 0.0], direction: [0.7071067811865476, -0.7071067811865476, 0.0], forward_max_N: 51.5, reverse_max_N: 39.9}
    - {name: T5, position_m: [0.0, 0.109, -0.077], direction: [0.0, 0.0, 1.0], forward_max_N: 51.5, reverse_max_N: 39.9}
    - {name: T6, position_m: [0.0, -0.109, -0.077], direction: [0.0, 0.0, 1.0], forward_max_N: 51.5, reverse_max_N: 39.9}

docking:
  rod_tip_m: [0.0, 0.0, 0.2]            # assumed: as models/bluerov2_heavy.yaml
  camera_m: [0.1, 0.0, 0.13]            # assumed: as models/bluerov2_heavy.yaml
