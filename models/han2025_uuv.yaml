# The 1440 kg UUV of Han et al. (2025), J. Mar. Sci. Eng. 13, 1861 (see docs/paper.md §3-§4).
# SI units; body frame x forward, y starboard, z down; Fossen's signs (derivatives negative).
# Each value says where it comes from: "paper Table 1", "paper eq. N" or "assumed: <reason>".
schema: 2
name: han2025_uuv

rigid_body:
  mass_kg: 1440                         # paper Table 1
  inertia_kg_m2: [460, 1400, 1800]      # paper Table 1 (I_x, I_y, I_z about the CG)
  length_m: 5.0                         # assumed: a 0.6 m hull of 1.4 m^3 displacement is ~5 m long
  diameter_m: 0.6                       # assumed: see length_m

hydrostatics:
  net_buoyancy_N: 200                   # paper Table 1: F_B = B - W (positively buoyant)
  gm_longitudinal_m: 0.03               # paper Table 1: GM_L, pitch restoring B GM_L sin(theta)
  gm_transverse_m: 0.03                 # assumed: CB straight above CG, so GM_T = GM_L
  gravity_m_s2: 9.81                    # assumed: standard gravity
  water_density_kg_m3: 1025             # assumed: sea water

added_mass:                             # [kg, kg m^2]
  X_udot: -217                          # paper Table 1
  Y_vdot: -1700                         # paper Table 1 ("1,700" with its minus restored, docs/paper.md §3)
  Z_wdot: -1700                         # paper Table 1 (as Y_vdot)
  K_pdot: -30                           # assumed: thin-walled round hull, small roll added inertia
  M_qdot: -3500                         # assumed: slender-body strip theory, Y_vdot L^2 / 12 = 3540
  N_rdot: -3500                         # assumed: as M_qdot (axisymmetric hull)

linear_damping:                         # [N s/m, N m s/rad]
  X_u: -400                             # assumed: with X_uu, top surge speed ~2.6 m/s (5 kn) at 1200 N
  Y_v: -600                             # assumed: with Y_vv, top sway speed ~1.6 m/s at 1200 N
  Z_w: -800                             # assumed: with Z_ww, free ascent (200 N) at ~0.24 m/s
  K_p: -200                             # assumed: lightly damped roll
  M_q: -2000                            # assumed: pitch damping ratio ~0.5 with GM_L restoring
  N_r: -2000                            # assumed: as M_q

quadratic_damping:                      # [kg/m, kg m^2/rad^2]
  X_uu: -10                             # paper Table 1
  Y_vv: -80                             # paper Table 1
  Z_ww: -200                            # paper Table 1
  K_pp: -50                             # assumed: not given
  M_qq: -800                            # assumed: not given
  N_rr: -800                            # assumed: as M_qq

thrusters:
  max_thrust_N: 600                     # paper §5.1: tau_max per thruster
  rated_rpm: 1500                       # assumed: the thrust-rpm map T = K n|n| gives 600 N here
  lag:                                  # paper eq. 7: G(s) = 0.56 / (s^2 + 1.14 s + 0.57)
    gain: 0.56
    a1: 1.14
    a0: 0.57
  units:
    # T1, T2: horizontal mains. Assumed: a coaxial contra-rotating pair on the centre line,
    # as the paper's allocation T1 = T2 = tau_u / 2 never uses differential thrust for yaw.
    - {name: T1, position_m: [-2.5, 0.0, 0.0], direction: [1.0, 0.0, 0.0]}
    - {name: T2, position_m: [-2.5, 0.0, 0.0], direction: [1.0, 0.0, 0.0]}
    # T3 stern / T4 bow vertical tunnels at L2 = 1.6 m, L1 = 1.9 m (assumed), thrust positive down.
    - {name: T3, position_m: [-1.6, 0.0, 0.0], direction: [0.0, 0.0, 1.0]}
    - {name: T4, position_m: [1.9, 0.0, 0.0], direction: [0.0, 0.0, 1.0]}
    # T5 stern / T6 bow lateral tunnels at L3 = 1.7 m, L4 = 2.0 m (assumed), positive starboard.
    - {name: T5, position_m: [-1.7, 0.0, 0.0], direction: [0.0, 1.0, 0.0]}
    - {name: T6, position_m: [2.0, 0.0, 0.0], direction: [0.0, 1.0, 0.0]}

docking:
  rod_tip_m: [0.0, 0.0, 0.8]            # assumed: belly rod, 0.5 m below the 0.3 m hull radius
  camera_m: [0.5, 0.0, 0.3]             # assumed: downward camera 0.5 m ahead of the rod, so it
                                        # looks straight down at the light array when docked
