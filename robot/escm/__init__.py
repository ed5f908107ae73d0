"""The hip and knee eccentric slider-crank (ESCM) lead-screw mechanisms of seed 000.

Seed 000 (Wang, Hou et al. 2014, "A novel leg orthosis ...") drives the hip and the knee
of the orthosis with a lead screw whose nut is turned by a DC motor through a timing
belt.  This package holds the geometry of both mechanisms: the lever of the screw about
the joint, the screw length (the distance between the two pivots of the screw), its
velocity, the inverse maps screw -> joint, and the force <-> torque conversion.

Units: SI throughout (metres, radians, seconds, newtons, N m).  Every function that
takes joint angles is vectorised: it accepts a scalar or an array of any shape and
returns an array of the same shape (a NumPy scalar for a scalar).

Where things are: :mod:`robot.escm.kernels` the formulas, written once (the numpy methods
and the compiled validator pass :mod:`robot._fast` both call them); :mod:`robot.escm.hip`
and :mod:`robot.escm.knee` the two mechanisms; :mod:`robot.escm.common` what they share
(statics, dead points, extremes over a range).

Sign of force and torque.  ``force_n`` is the axial force along the screw and
``torque_nm = force_n * lever_m``, the lever being positive on the design branch, so a
positive force drives the joint towards larger angles and the published magnitudes
(1000 N -> 57.7 .. 200 N m at the hip) come out positive.  For the hip that force is a
*pull* (the screw shortens as the hip flexes, ``d d_LS1/dq = -d1``); for the knee it is
a *push* (the screw lengthens as the knee extends, ``d d_LS2/dq = +lever``).  Virtual
work: ``torque * dq = force * (-d d_LS1)`` (hip) and ``= force * d d_LS2`` (knee);
:attr:`HipESCM.screw_sign` / :attr:`KneeESCM.screw_sign` hold that -1 / +1.

Published figures (tests/robot/test_mechanism.py): all reproduce from the published designs
except two last digits of Fig. 5.  Unoptimised d2 minimum: the paper's -73.74 mm is
the 1-deg sample -73.7479 mm *truncated* (rounded it is -73.75; exact -73.7647 mm at
-129.335 deg).  Optimised d_LS2 maximum: 229.9846 mm at -10 deg (an end of the range,
so independent of sampling), i.e. 229.98, not the printed 229.99; an unrounded design
that rounds to (94, 77, 66 deg), e.g. (93.9934, 77.0040, 65.9925 deg), gives 229.99
and every other Fig. 5(b)/6(a) figure, so the paper likely plotted the optimiser's
unrounded output.
"""

from __future__ import annotations

from .common import Extremes, extremes_on_grid
from .hip import HipESCM, hip_lever_m, hip_screw_length_m
from .knee import (
    KneeESCM,
    KneeLimits,
    knee_d2_m,
    knee_lever_m,
    knee_points_m,
    knee_screw_length_eq42_m,
    knee_screw_length_m,
)

__all__ = [
    "Extremes",
    "HipESCM",
    "KneeESCM",
    "KneeLimits",
    "hip_lever_m",
    "hip_screw_length_m",
    "knee_points_m",
    "knee_d2_m",
    "knee_screw_length_m",
    "knee_screw_length_eq42_m",
    "knee_lever_m",
    "extremes_on_grid",
]
