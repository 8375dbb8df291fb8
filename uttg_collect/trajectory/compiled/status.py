"""Result codes of the kernels (nopython code cannot raise formatted exceptions); ``smoothing_spline.
raise_for_status`` turns them into ``SplineError`` with a message that says what to fix."""

OK = 0
NON_POSITIVE_INTERVAL = 1
M_NOT_POSITIVE_DEFINITE = 2
A_NOT_POSITIVE_DEFINITE = 3
DEGENERATE_ACCELERATION_CONDITIONS = 4
NAN_STRETCH = 5
NEGATIVE_WEIGHT = 6
