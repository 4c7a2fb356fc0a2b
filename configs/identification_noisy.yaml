# The identification check with the scenario's own sensor noise (docs/vehicle-from-description-or-log.md):
# the excitation flight (identification_excitation.yaml: navigation velocity noise 5 mm/s, the
# DVL's current 2 cm/s, as the paper scenario states them) flown by a plant whose hydrodynamics,
# buoyancy and CB differ from the vehicle file by KNOWN amounts. Identified with
# models/han2025_uuv.yaml as the prior, the truth is these factors x the prior (plus the offsets).
schema: 2
base: identification_excitation.yaml
plant:                       # the truth (the file's vehicle x these, whatever vehicle a layer names)
  vehicle: ../models/han2025_uuv.yaml
  added_mass_scale: 1.2
  linear_damping_scale: 1.3
  quadratic_damping_scale: 0.8
  net_buoyancy_pct: 1.0      # B - W: 200 N + 1 % of the weight (141.3 N)
  cb_offset_m: [0.02, 0.0, -0.01]   # the CB 2 cm forward and 1 cm higher than the file's
  thrusters: {efficiency: 0.9}
