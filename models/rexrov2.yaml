# Imported by `uuv-casadi model import` from
#   tests/data/rexrov2/rexrov2_description/robots/rexrov2_default.xacro.
# Frames: the description's x forward, y left, z up -> x forward, y starboard, z down:
# vectors (x, -y, -z), inertia T I T with T = diag(1, -1, -1); the underwater-object
# plugin's matrices as given (already in that frame). controlled_dofs: the derived default.
# Not converted: plugins not converted (the vehicle file has no place for them):
#   uuv_gazebo_ros_cpc_plugin, uuv_gazebo_ros_dvl_plugin, uuv_gazebo_ros_imu_plugin,
#   uuv_gazebo_ros_magnetometer_plugin, uuv_gazebo_ros_pose_gt_plugin,
#   uuv_gazebo_ros_rpt_plugin, uuv_gazebo_ros_subsea_pressure_plugin,
#   uuv_joint_state_publisher
schema: 2
name: rexrov2  # <robot name> of rexrov2_default.xacro

rigid_body:
  mass_kg: 1863.233                                                       # sum of 25 links' <inertial> <mass> (base_link: 1862.87)
  inertia_kg_m2: [525.539551213, 794.695820762, 691.748587226]            # 25 links' <inertial> <inertia ixx iyy izz>, merged about the CG, T I T
  inertia_products_kg_m2: [1.44921233147, 33.2893158183, -2.59521858599]  # <inertia ixy ixz iyz> merged: I_xy, I_xz, I_yz = -(T I T) off-diagonals
  cg_m: [0.000176458464937, -5.28246869823e-06, -7.17696069144e-05]       # 25 links' <inertial> <origin xyz>, mass-weighted, (x, -y, -z)
  length_m: 2.6                                                           # underwater-object plugin <box><length>
  diameter_m: 1.6                                                         # <box> max(<width>, <height>)

hydrostatics:
  net_buoyancy_N: 259.9481268  # <volume> 1.83826 m^3 x <fluid_density> 1028.0 x g - W
  cb_m: [0.0, 0.0, -0.3]       # <center_of_buoyancy> 0.0 0.0 0.3, (x, -y, -z)
  gravity_m_s2: 9.81           # --gravity (the world's, not in the description)
  water_density_kg_m3: 1028.0  # <fluid_density>

added_mass_matrix:                                         # <added_mass> (already x fwd, y stbd, z down: HMFossen applies it to ToNED velocities)
  - [779.79, -6.8773, -103.32, 8.5426, -165.54, -7.8033]   # <added_mass> row 1
  - [-6.8773, 1222.0, 51.29, 409.44, -5.8488, 62.726]      # <added_mass> row 2
  - [-103.32, 51.29, 3659.9, 6.1112, -386.42, 10.774]      # <added_mass> row 3
  - [8.5426, 409.44, 6.1112, 534.9, -10.027, 21.019]       # <added_mass> row 4
  - [-165.54, -5.8488, -386.42, -10.027, 842.69, -1.1162]  # <added_mass> row 5
  - [-7.8033, 62.726, 10.775, 21.019, -1.1162, 224.32]     # <added_mass> row 6
linear_damping:                                            # <linear_damping> (already x fwd, y stbd, z down: HMFossen applies it to ToNED velocities)
  X_u: -74.82                                              # <linear_damping>[0] (surge)
  Y_v: -69.48                                              # <linear_damping>[1] (sway)
  Z_w: -728.4                                              # <linear_damping>[2] (heave)
  K_p: -268.8                                              # <linear_damping>[3] (roll)
  M_q: -309.77                                             # <linear_damping>[4] (pitch)
  N_r: -105.0                                              # <linear_damping>[5] (yaw)
quadratic_damping:                                         # <quadratic_damping> (already x fwd, y stbd, z down: HMFossen applies it to ToNED velocities)
  X_uu: -748.22                                            # <quadratic_damping>[0] (surge)
  Y_vv: -992.53                                            # <quadratic_damping>[1] (sway)
  Z_ww: -1821.01                                           # <quadratic_damping>[2] (heave)
  K_pp: -672.0                                             # <quadratic_damping>[3] (roll)
  M_qq: -774.44                                            # <quadratic_damping>[4] (pitch)
  N_rr: -523.27                                            # <quadratic_damping>[5] (yaw)

thrusters:
  max_thrust_N: 1540.0                                                  # thruster_manager.yaml thruster_manager.max_thrust (the description states no limit)
  rated_rpm: 2299.98147812                                              # sqrt(max thrust / <rotorConstant> 0.0265469607444) rad/s x 60/(2 pi): T = k w|w|, w in rad/s
  lag: {time_constant_s: 0.05}                                          # <dynamics><type> FirstOrder <timeConstant>
  units:
    - name: thruster_0                                                  # thruster plugin rexrov2_0_thruster_model, joint rexrov2/thruster_0_joint
      position_m: [0.4878, 0.0, -0.2373]                                # <joint><origin xyz> from the base link, (x, -y, -z)
      direction: [2.26794896702e-07, -1.0, 0.0]                         # <joint><axis> turned by <origin rpy>, (x, -y, -z)
    - name: thruster_1                                                  # thruster plugin rexrov2_1_thruster_model, joint rexrov2/thruster_1_joint
      position_m: [-0.8217, 0.0, -0.589]                                # <joint><origin xyz> from the base link, (x, -y, -z)
      direction: [0.258819227658, 0.0, -0.965925777373]                 # <joint><axis> turned by <origin rpy>, (x, -y, -z)
    - name: thruster_2                                                  # thruster plugin rexrov2_2_thruster_model, joint rexrov2/thruster_2_joint
      position_m: [0.8654, 0.5322, -0.5332]                             # <joint><origin xyz> from the base link, (x, -y, -z)
      direction: [8.67906851532e-08, -0.382683589513, -0.923879467418]  # <joint><axis> turned by <origin rpy>, (x, -y, -z)
    - name: thruster_3                                                  # thruster plugin rexrov2_3_thruster_model, joint rexrov2/thruster_3_joint
      position_m: [0.8654, -0.5322, -0.5332]                            # <joint><origin xyz> from the base link, (x, -y, -z)
      direction: [8.67906851532e-08, -0.382683589513, 0.923879467418]   # <joint><axis> turned by <origin rpy>, (x, -y, -z)
    - name: thruster_4                                                  # thruster plugin rexrov2_4_thruster_model, joint rexrov2/thruster_4_joint
      position_m: [-0.7076, -0.5129, -0.2404]                           # <joint><origin xyz> from the base link, (x, -y, -z)
      direction: [0.906307813661, -0.422618204645, 0.0]                 # <joint><axis> turned by <origin rpy>, (x, -y, -z)
    - name: thruster_5                                                  # thruster plugin rexrov2_5_thruster_model, joint rexrov2/thruster_5_joint
      position_m: [-0.7076, 0.5129, -0.2404]                            # <joint><origin xyz> from the base link, (x, -y, -z)
      direction: [0.906307813661, 0.422618204645, 0.0]                  # <joint><axis> turned by <origin rpy>, (x, -y, -z)

docking:
  rod_tip_m: [0.0, 0.0, 0.8]  # assumed: no docking rod in a description; under the origin, on the hull's underside
  camera_m: [0.26, 0.0, 0.8]  # assumed: a downward camera a tenth of the length ahead of the rod
