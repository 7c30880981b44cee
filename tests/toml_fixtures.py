"""Small input files shared by the command-line tests: one spur pair (25/44 teeth, module 7 mm,
the sugar-mill stage I sun–planet pair) with its material; `PAIR` with bores, `PAIR_NO_BORE`
without (rim terms off, as the bad-input corpus needs for its undercut case)."""

PAIR_NO_BORE = """
[pair]
teeth = [25, 44]
module_mm = 7.0
pressure_angle_deg = 20.0
face_width_mm = 140.0
profile_shift = [0.3387, 0.1872]
internal = false
[material]
youngs_modulus_Pa = 2.06e11
poisson = 0.3
"""

PAIR = PAIR_NO_BORE.replace("internal = false\n", "internal = false\nbore_diameter_mm = [80, 150]\n")
