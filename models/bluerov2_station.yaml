# A docking station for the BlueROV2 (models/bluerov2_heavy.yaml): a 3 m towed frame (or a
# small AUV) carrying a fork scaled to the ROV's 0.46 x 0.58 m footprint. Every value is
# assumed: the paper's mother ship (models/mothership.yaml) scaled by the vehicles' lengths
# (0.457 m / 5 m, about 1/10), the fork's mouth and the lights kept below the ROV's skid.
# Body frame x forward, y starboard, z down; positions from its CG [m].
schema: 2
name: bluerov2_station
length_m: 3.0                           # assumed
diameter_m: 0.6                         # assumed
fork:
  position_m: [0.0, 0.0, -0.3]          # assumed: fork root on the deck (deck = -radius)
  entry_height_m: 0.15                  # assumed: the mouth 0.15 m above the deck
  opening_angle_deg: 90                 # as the paper's fork
light_array_m: [0.1, 0.0, -0.3]         # assumed: under the ROV's camera when docked (0.1 m
                                        # ahead of its rod)
usbl_transponder_m: [0.0, 0.0, -0.3]    # assumed: on the deck next to the fork
