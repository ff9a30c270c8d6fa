"""Exact geometry of lines in the unit square, for the tests' references."""

import numpy as np


def chord(point, direction, lo=-np.inf, hi=np.inf):
    """(s0, s1): where point + s·direction, lo < s < hi, is inside [0, 1]² (slab method).

    s1 < s0 when the line misses the square.
    """
    for k in range(2):
        if abs(direction[k]) < 1e-300:
            if not 0 <= point[k] <= 1:
                return 0.0, -1.0
            continue
        s0, s1 = sorted(((0 - point[k]) / direction[k], (1 - point[k]) / direction[k]))
        lo, hi = max(lo, s0), min(hi, s1)
    return lo, hi


def length_in_square(point, direction, lo=-np.inf, hi=np.inf):
    """Length of point + s·direction (unit), lo < s < hi, inside [0, 1]²."""
    s0, s1 = chord(point, direction, lo, hi)
    return max(0.0, s1 - s0)
