"""The 2R1T parallel ankle mechanism of seed 003 (Jia, Che, Liu, Xiong, Huang): its design.

Topology 2-PSS-R(2-RRR-PR): two actuated P-S-S limbs (2 and 4) and a planar 2-RRR-PR
mechanism (limbs 1 and 3 actuated at their base revolutes, plus the passive PR limb) that
is carried by a bracket turning about the base x axis.  The platform translates by ``r``
along the bracket's P joint, turns by ``psi`` (inversion/eversion) with the bracket about
x, and by ``theta`` (plantar/dorsiflexion) about the PR limb's R joint (axis v).  Four
actuators drive three degrees of freedom: the mechanism is redundantly actuated.

Units and frames
----------------
Every length is in units of ``a1`` (the paper normalises by it, eq. 23), so ``r`` and the
slider positions ``q2``, ``q4`` are dimensionless; angles are radians.  Base frame K: origin
O at the base centre, z normal to the base, x towards B1; B_i at angle beta_i = (i-1) pi/2.
Screws are written at O' in axes parallel to K (the paper's frame K_0): a twist is
``(v_O', omega)`` (eq. 14) and a wrench ``(f, m_O')``; their virtual coefficient is the
power ``f . v_O' + m_O' . omega``.

The design is six ratios lambda1..lambda6 (eq. 23), checked once against eq. 24 here; the
kinematics (:mod:`.kinematics`) and transmission indices (:mod:`.transmission`) take it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from .._checks import finite
from ..errors import InputError

__all__ = [
    "AnkleDesign",
    "CASE_LIMBS",
    "CASE_REMOVED_LIMB",
    "LAMBDA_BOUNDS",
    "LAMBDA_NAMES",
    "PSI_RANGE_RAD",
    "TABLE2_LAMBDAS",
    "TABLE2_MEAN_INDEX",
    "THETA_RANGE_RAD",
    "make_design",
]

#: Eq. 24: lower and upper bounds of lambda1..lambda6.
LAMBDA_BOUNDS: tuple[tuple[float, float], ...] = (
    (0.5, 1.0), (0.5, 1.5), (2.0, 3.0), (5.0, 6.0), (4.0, 5.0), (1.5, 2.0),
)
#: Eq. 23: what each lambda is (every length divided by a1).
LAMBDA_NAMES: tuple[str, ...] = (
    "a2/a1 (platform radius of the P-S-S limbs)",
    "b1/a1 (base radius of the RRR limbs)",
    "b2/a1 (base radius of the P-S-S limbs)",
    "l21/a1 (distal link of the RRR limbs)",
    "l22/a1 (rod of the P-S-S limbs)",
    "l11/a1 (proximal, actuated link of the RRR limbs)",
)
#: Table 2: the published optimum and its mean transmission index.
TABLE2_LAMBDAS: tuple[float, ...] = (0.997, 1.498, 2.941, 5.003, 4.956, 1.582)
TABLE2_MEAN_INDEX = 0.7283
#: The task workspace (section 2, [26]): inversion/eversion and plantar/dorsiflexion.
PSI_RANGE_RAD: tuple[float, float] = (math.radians(-20.0), math.radians(20.0))
THETA_RANGE_RAD: tuple[float, float] = (math.radians(-40.0), math.radians(40.0))
#: Table 1: the limb each case removes, and the actuated limbs it keeps.
CASE_REMOVED_LIMB: tuple[int, ...] = (4, 3, 2, 1)
CASE_LIMBS: tuple[tuple[int, int, int], ...] = ((1, 2, 3), (1, 2, 4), (1, 3, 4), (2, 3, 4))

# --------------------------------------------------------------------------------------
# Design
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class AnkleDesign:
    """The six design variables of eq. 23, checked against eq. 24 once, here.

    Symmetry (section 6): a3 = a1, b3 = b1, l13 = l11, l23 = l21, a4 = a2, b4 = b2,
    l24 = l22.  Lengths are in units of a1 (``a1 == 1``).

    Raises:
        InputError: field ``lambdas[i]`` (0-based, as a REST caller sends the list) for a
            value that is not a finite number or lies outside eq. 24's bounds.
    """

    lambda1: float
    lambda2: float
    lambda3: float
    lambda4: float
    lambda5: float
    lambda6: float

    def __post_init__(self) -> None:
        for i, name in enumerate(("lambda1", "lambda2", "lambda3", "lambda4", "lambda5",
                                  "lambda6")):
            lo, hi = LAMBDA_BOUNDS[i]
            value = getattr(self, name)
            allowed = f"{lo:g}..{hi:g} (eq. 24, {name} = {LAMBDA_NAMES[i]})"
            v = finite(f"lambdas[{i}]", value, allowed)
            if not lo <= v <= hi:
                raise InputError(f"lambdas[{i}]", v, allowed,
                                 f"lambdas[{i}] ({name}) = {v:g} is outside eq. 24's bounds")
            object.__setattr__(self, name, v)

    @classmethod
    def from_lambdas(cls, lambdas: Sequence[float]) -> AnkleDesign:
        """A design from the list ``[lambda1, ..., lambda6]``; checks the count too."""
        try:
            values = list(lambdas)
        except TypeError:
            raise InputError("lambdas", lambdas, "a list of six numbers (eq. 23)",
                             "lambdas must be a list of six numbers") from None
        if len(values) != 6:
            raise InputError("lambdas", len(values), "exactly 6 values (lambda1..lambda6, eq. 23)",
                             f"lambdas has {len(values)} values; eq. 23 defines six")
        return cls(*values)

    @property
    def lambdas(self) -> tuple[float, float, float, float, float, float]:
        return (self.lambda1, self.lambda2, self.lambda3, self.lambda4, self.lambda5,
                self.lambda6)

    # the physical lengths in units of a1 (eq. 23)
    a1 = 1.0

    @property
    def a2(self) -> float:
        return self.lambda1

    @property
    def b1(self) -> float:
        return self.lambda2

    @property
    def b2(self) -> float:
        return self.lambda3

    @property
    def l21(self) -> float:
        return self.lambda4

    @property
    def l22(self) -> float:
        return self.lambda5

    @property
    def l11(self) -> float:
        return self.lambda6


def make_design(lambdas: Sequence[float]) -> AnkleDesign:
    """Check ``[lambda1..lambda6]`` (count and eq. 24) and return the :class:`AnkleDesign`."""
    return AnkleDesign.from_lambdas(lambdas)

