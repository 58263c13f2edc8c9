# One step of the walking plan (thesis Eqs. 3.7-3.8): body travel along a circular arc.
float64 length_m             # -0.2..0.5 (< 0: backwards)
float64 turn_radius_m        # r_c: > 0 turns right, < 0 left, +-inf straight
float64 lateral_m            # then sideways in the arc's end frame, + left
