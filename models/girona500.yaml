# The Girona 500 AUV (University of Girona, CIRS): a hovering AUV with five thrusters (two
# surge, two heave, one sway) and a passive roll, as UWSim's vehicle-dynamics node simulates
# it: uji-ros-pkg/underwater_simulation, underwater_vehicle_dynamics/config/dynamics_g500.yaml
# ("G5"; last changed in commit f92bc8505392314375c338147b0b495abbb86d93, unchanged at
# 7f4a276c55f34524e418f56a6da401172943f886, BSD) read with the equations of the same node,
# underwater_vehicle_dynamics/src/dynamics.py ("DY", same commits): Fossen's model with
# v_dot = M^-1 (B(du) du - (C - D) v - g), M = Mrb + Ma, D = diag(damping + quadratic |v|),
# g for a CB at the origin and the CG at gravity_center, du the commands after a
# first-order lag. A simulator's set, not an identification (docs/vehicles.md).
# SI units; body frame x forward, y starboard, z down (DY's kinematics and g are Fossen's).
schema: 2
name: girona500

rigid_body:
  mass_kg: 98.0                        # G5 g500/dynamics/mass
  # G5's Mrb has diag(8, 8, 8) in its rotational block (`tensor`), the inertia about the
  # origin the node integrates with; about the CG 0.05 m below it (parallel axis, m zg^2 =
  # 0.245 kg m^2 off roll and pitch) so that the toolkit's M_RB equals G5's Mrb exactly
  inertia_kg_m2: [7.755, 7.755, 8.0]   # G5 Mrb / tensor 8.0 - 98 * 0.05^2 (roll, pitch); 8.0 (yaw)
  cg_m: [0.0, 0.0, 0.05]               # G5 gravity_center (below the origin: DY's g has
                                       # zg W sin(phi) as the restoring roll moment; Mrb's
                                       # m zg = 4.9 couplings)
  length_m: 1.5                        # assumed: the size the Girona 500 is usually given
                                       # (1.5 m long, 1 m high and wide; Ribas et al., IEEE/ASME
                                       # T-Mech 17(1), 2012, not checked here); not in G5
  diameter_m: 1.0                      # assumed: see length_m

hydrostatics:
  # DY's buoyancy is a sphere of G5's radius 0.286 m: rho g (4/3) pi r^3 = 961.293 N,
  # against W = 98 * 9.81 = 961.380 N (the set is neutral to 0.01 %)
  net_buoyancy_N: -0.087141181         # G5 radius, density, mass, g through DY gravity()
  cb_m: [0.0, 0.0, 0.0]                # DY gravity(): the buoyancy acts at the origin
  gravity_m_s2: 9.81                   # G5 g500/dynamics/g
  water_density_kg_m3: 1000.0          # G5 g500/dynamics/density (fresh water)

added_mass:                            # [kg, kg m^2]; G5 Ma (positive, added to Mrb: Fossen's
  X_udot: -49.0                        # M_A; its derivatives are the negatives)
  Y_vdot: -49.0                        # G5 Ma[1][1]
  Z_wdot: -49.0                        # G5 Ma[2][2]
  K_pdot: 0.0                          # G5 Ma[3][3]
  M_qdot: 0.0                          # G5 Ma[4][4]
  N_rdot: 0.0                          # G5 Ma[5][5]

linear_damping:                        # [N s/m, N m s/rad]; G5 damping (DY: D = diag(damping +
  X_u: 0.0                             # quadratic |v|) enters as +D v in the forces: Fossen's
  Y_v: 0.0                             # signs, negative)
  Z_w: 0.0                             # G5 damping[2]
  K_p: -130.0                          # G5 damping[3]
  M_q: -130.0                          # G5 damping[4]
  N_r: -130.0                          # G5 damping[5]

quadratic_damping:                     # [kg/m, kg m^2/rad^2]
  X_uu: -148.0                         # G5 quadratic_damping[0]
  Y_vv: -148.0                         # G5 quadratic_damping[1]
  Z_ww: -148.0                         # G5 quadratic_damping[2]
  K_pp: -180.0                         # G5 quadratic_damping[3]
  M_qq: -180.0                         # G5 quadratic_damping[4]
  N_rr: -180.0                         # G5 quadratic_damping[5]

# controlled_dofs left to the default: the five DOFs the thrusters act on (G5's allocation
# has no roll row); roll is passive, held by the CG 0.05 m below the CB (48 N m/rad).

thrusters:
  # G5 allocation_matrix: thrust = ct du |du| with ct = ctf = ctb = 6.835e-5, du the command
  # saturated at +-1 (actuators_maxsat / minsat) times actuators_gain 1500: T_max = 6.835e-5
  # * 1500^2 = 153.79 N either way. DY lags du, not the thrust (thrustersDynamics), as the
  # toolkit lags rpm: du is this file's rpm
  rated_rpm: 1500.0                    # G5 actuators_gain (the command's full scale)
  max_thrust_N: 153.7875               # G5 ctf * actuators_gain^2 (ctb the same: symmetric)
  lag: {time_constant_s: 0.2}          # G5 actuators_tau (DY: backward Euler of du' = (u - du) / tau)
  # Positions and directions: those whose allocation B (force, r x force) equals G5's column
  # by column (dv = 0.35 m, dh = 0.4 m its moment arms); G5's matrix fixes no coordinate
  # along a unit's own thrust line (x of the surge pair, y of the sway unit: assumed 0)
  units:
    - {name: surge_port, position_m: [0.0, -0.4, 0.0], direction: [-1.0, 0.0, 0.0]}       # G5 column 0: X = -ct, N = -ct dh
    - {name: surge_starboard, position_m: [0.0, 0.4, 0.0], direction: [-1.0, 0.0, 0.0]}   # G5 column 1: X = -ct, N = +ct dh
    - {name: heave_aft, position_m: [-0.35, 0.0, 0.0], direction: [0.0, 0.0, -1.0]}       # G5 column 2: Z = -ct, M = -ct dv
    - {name: heave_fore, position_m: [0.35, 0.0, 0.0], direction: [0.0, 0.0, -1.0]}       # G5 column 3: Z = -ct, M = +ct dv
    - {name: sway, position_m: [0.0, 0.0, 0.0], direction: [0.0, 1.0, 0.0]}               # G5 column 4: Y = +ct

docking:
  rod_tip_m: [0.0, 0.0, 0.8]           # assumed: a 0.3 m rod under the 1 m-high frame's underside
  camera_m: [0.15, 0.0, 0.5]           # assumed: a downward camera a tenth of the length ahead
