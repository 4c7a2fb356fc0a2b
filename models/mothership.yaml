# The mother ship: a large UUV carrying the Y-shaped docking fork on its back (docs/paper.md §1, §7).
# Body frame x forward, y starboard, z down; positions from its CG [m]. Its motion is set by
# the scenario (configs/*.yaml), not here.
schema: 2
name: mothership
length_m: 20.0                          # assumed: a large UUV, 10x the docking vehicle's mass class
diameter_m: 2.2                         # assumed
fork:
  position_m: [0.0, 0.0, -1.1]          # assumed: fork root on the deck, amidships (deck = -radius)
  entry_height_m: 0.5                   # assumed: the fork's mouth is 0.5 m above the deck
  opening_angle_deg: 90                 # paper §5.1: theta_c = 90 deg
light_array_m: [0.5, 0.0, -1.1]         # assumed: guidance lights on the deck just ahead of the fork
usbl_transponder_m: [0.0, 0.0, -1.1]    # assumed: on the deck next to the fork
