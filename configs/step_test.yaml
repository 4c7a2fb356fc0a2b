# The 4-DOF step test of the paper's Fig. 10/11 (docs/paper.md §8) on the paper scenario's vehicle:
# from rest at (0, 0, 9 m), zero attitude, steps in x, y, z and psi under one PID; each
# prediction model variant predicts the vehicle `horizon` steps ahead with the commands
# actually applied, discretised as the scenario's short phase is (`uuv-casadi steptest`).
schema: 2
base: paper_docking.yaml
step_test:
  start_m: [0.0, 0.0, 9.0]   # paper: (0, 0, 9 m), at rest, zero attitude
  step_m: [3.0, 3.0, 1.5]    # assumed: the paper's step sizes are not given
  step_psi_deg: 20.0         # assumed
  duration_s: 120.0
  horizon: 60                # 6 s ahead at dt = 0.1 s, the short phase's horizon
  stride: 10                 # one prediction every 1 s
  dt: 0.1
  pid:                       # assumed: a PID that settles through the 7 s thruster lag
    dt: 0.1                  # (the paper's gains limit-cycle with the lag, see docs/model.md)
    x: {p: 80, i: 0.001, d: 3000}
    y: {p: 150, i: 0.001, d: 4000}
    z: {p: 150, i: 1.0, d: 6000}
    theta: {p: 2000, i: 0.0, d: 20000}
    psi: {p: 1500, i: 0.3, d: 30000}
    max_force: [1200, 1110, 1105, 2100, 2220]
    integral_limit: 400
