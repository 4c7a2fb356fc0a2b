# Imported by `uuv-casadi model import` from
#   tests/data/uuv_simulator/uuv_descriptions/robots/rexrov_default.xacro.
# Frames: the description's x forward, y left, z up -> x forward, y starboard, z down:
# vectors (x, -y, -z), inertia T I T with T = diag(1, -1, -1); the underwater-object
# plugin's matrices as given (already in that frame). controlled_dofs: the derived default.
# Not converted: plugins not converted (the vehicle file has no place for them):
#   uuv_gazebo_ros_dvl_plugin, uuv_gazebo_ros_imu_plugin, uuv_gazebo_ros_magnetometer_plugin,
#   uuv_gazebo_ros_pose_gt_plugin, uuv_gazebo_ros_rpt_plugin,
#   uuv_gazebo_ros_subsea_pressure_plugin, uuv_joint_state_publisher
schema: 2
name: rexrov  # <robot name> of rexrov_default.xacro

rigid_body:
  mass_kg: 1863.234                                                       # sum of 26 links' <inertial> <mass> (base_link: 1862.87)
  inertia_kg_m2: [525.537092396, 794.703894588, 691.757667894]            # 26 links' <inertial> <inertia ixx iyy izz>, merged about the CG, T I T
  inertia_products_kg_m2: [1.44990128941, 33.2863453506, -2.59362554672]  # <inertia ixy ixz iyz> merged: I_xy, I_xz, I_yz = -(T I T) off-diagonals
  cg_m: [0.000171921508517, -4.0252593072e-06, -7.28954538185e-05]        # 26 links' <inertial> <origin xyz>, mass-weighted, (x, -y, -z)
  length_m: 2.6                                                           # underwater-object plugin <box><length>
  diameter_m: 1.6                                                         # <box> max(<width>, <height>)

hydrostatics:
  net_buoyancy_N: 259.9383168  # <volume> 1.83826 m^3 x <fluid_density> 1028.0 x g - W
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
  max_thrust_N: 2000.0                                               # thruster_manager.yaml thruster_manager.max_thrust (the description states no limit)
  rated_rpm: 24255.2375825                                           # sqrt(max thrust / <rotorConstant> 0.00031) rad/s x 60/(2 pi): T = k w|w|, w in rad/s
  lag: {time_constant_s: 0.05}                                       # <dynamics><type> FirstOrder <timeConstant>
  units:
    - name: thruster_0                                               # thruster plugin rexrov_0_thruster_model, joint rexrov/thruster_0_joint
      position_m: [-0.890895, -0.334385, -0.528822]                  # <joint><origin xyz> from the base link, (x, -y, -z)
      direction: [0.159742688484, 0.213610115461, -0.963770196701]   # <joint><axis> turned by <origin rpy>, (x, -y, -z)
    - name: thruster_1                                               # thruster plugin rexrov_1_thruster_model, joint rexrov/thruster_1_joint
      position_m: [-0.890895, 0.334385, -0.528822]                   # <joint><origin xyz> from the base link, (x, -y, -z)
      direction: [0.159742688484, -0.213610115461, -0.963770196701]  # <joint><axis> turned by <origin rpy>, (x, -y, -z)
    - name: thruster_2                                               # thruster plugin rexrov_2_thruster_model, joint rexrov/thruster_2_joint
      position_m: [0.890895, -0.334385, -0.528822]                   # <joint><origin xyz> from the base link, (x, -y, -z)
      direction: [-0.159742426679, 0.21360976537, -0.963770317688]   # <joint><axis> turned by <origin rpy>, (x, -y, -z)
    - name: thruster_3                                               # thruster plugin rexrov_3_thruster_model, joint rexrov/thruster_3_joint
      position_m: [0.890895, 0.334385, -0.528822]                    # <joint><origin xyz> from the base link, (x, -y, -z)
      direction: [-0.159742426679, -0.21360976537, -0.963770317688]  # <joint><axis> turned by <origin rpy>, (x, -y, -z)
    - name: thruster_4                                               # thruster plugin rexrov_4_thruster_model, joint rexrov/thruster_4_joint
      position_m: [-0.412125, -0.505415, -0.129]                     # <joint><origin xyz> from the base link, (x, -y, -z)
      direction: [0.707106861371, -0.707106701002, 0.0]              # <joint><axis> turned by <origin rpy>, (x, -y, -z)
    - name: thruster_5                                               # thruster plugin rexrov_5_thruster_model, joint rexrov/thruster_5_joint
      position_m: [-0.412125, 0.505415, -0.129]                      # <joint><origin xyz> from the base link, (x, -y, -z)
      direction: [0.707106861371, 0.707106701002, 0.0]               # <joint><axis> turned by <origin rpy>, (x, -y, -z)
    - name: thruster_6                                               # thruster plugin rexrov_6_thruster_model, joint rexrov/thruster_6_joint
      position_m: [0.412125, -0.505415, -0.129]                      # <joint><origin xyz> from the base link, (x, -y, -z)
      direction: [-0.707106540634, -0.707107021739, 0.0]             # <joint><axis> turned by <origin rpy>, (x, -y, -z)
    - name: thruster_7                                               # thruster plugin rexrov_7_thruster_model, joint rexrov/thruster_7_joint
      position_m: [0.412125, 0.505415, -0.129]                       # <joint><origin xyz> from the base link, (x, -y, -z)
      direction: [-0.707106540634, 0.707107021739, 0.0]              # <joint><axis> turned by <origin rpy>, (x, -y, -z)

docking:
  rod_tip_m: [0.0, 0.0, 0.8]  # assumed: no docking rod in a description; under the origin, on the hull's underside
  camera_m: [0.26, 0.0, 0.8]  # assumed: a downward camera a tenth of the length ahead of the rod
