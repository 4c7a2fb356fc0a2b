# A log to check `uuv-casadi identify` against (docs/vehicles.md "Identify from a log"): the
# excitation flight (identification_excitation.yaml) flown by a plant whose hydrodynamics
# differ from the vehicle file by KNOWN factors, with noise-free navigation and current
# estimate (the fit differentiates the logged velocities; with noise it is biased, see the docs).
# Identified with models/han2025_uuv.yaml as the prior, the truth is factor x prior.
schema: 2
base: identification_excitation.yaml
plant:                       # the truth: M_A x 1.2, D_L x 1.3, quadratic x 0.8, thrust x 0.9
  added_mass_scale: 1.2
  linear_damping_scale: 1.3
  quadratic_damping_scale: 0.8
  thrusters: {efficiency: 0.9}   # the log's thrust is what the units deliver: not identified
sensors:
  navigation: {position_noise_m: 0.0, depth_noise_m: 0.0, velocity_noise_m_s: 0.0,
               attitude_noise_deg: 0.0, rate_noise_deg_s: 0.0}
controllers:
  current_noise_m_s: 0.0     # the DVL's current estimate exact (its 2 cm/s noise biases D_L)
