# The step test of the paper's Fig. 10/11 (step_test.yaml) on the BlueROV2 Heavy
# (models/bluerov2_heavy.yaml): from rest at 2 m depth, level, steps in x, y, z and psi under
# one PID, roll and pitch held at zero; its predictions discretised as the scenario's short
# phase is (exactly: the T200 lag is too fast for the truncated series). Values are assumed.
schema: 2
base: bluerov2_docking.yaml
step_test:
  start_m: [0.0, 0.0, 2.0]   # assumed: the scenario's start depth
  step_m: [0.6, 0.6, 0.3]    # assumed: the paper's steps scaled to the vehicle (~1/5)
  step_psi_deg: 20.0         # assumed: as the paper vehicle's
  duration_s: 60.0           # assumed: many of the vehicle's ~1.5 s time constants
  horizon: 40                # 4 s ahead at dt = 0.1 s, the short phase's horizon
  stride: 10                 # one prediction every 1 s
  dt: 0.1
  pid:                       # gains derived from the vehicle (controller/pid.py)
    dt: 0.1
    max_force: vehicle       # the vehicle's largest forces through its allocation
    integral_limit: 10       # assumed anti-windup [N, N m], as the scenario's PID
