"""Schemas of the mechanism-design studio (PSO) and the 2R1T ankle mechanism."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from .schemas import In, Out

Pair = Annotated[list[Annotated[float, Field(ge=-1e4, le=1e4)]], Field(min_length=2, max_length=2)]


class HipBoundsIn(In):
    a1_mm: Pair | None = None
    b1_mm: Pair | None = None
    r1_mm: Pair | None = None
    beta1_deg: Pair | None = None


class KneeBoundsIn(In):
    a2_mm: Pair | None = None
    b2_mm: Pair | None = None
    beta2_deg: Pair | None = None


#: Most particle evaluations one design request may ask for (particles x iterations): about
#: 3 s of CPU here; the paper's 20 x 1000 is 20 000.
MAX_EVALUATIONS = 250_000


class DesignRequestBase(In):
    seed: int = Field(0, ge=0, le=2**32 - 1)
    particles: int = Field(20, ge=2, le=200)
    iterations: int = Field(1000, ge=1, le=5000,
                            description=f"particles x iterations <= {MAX_EVALUATIONS}")



def check_work(req: DesignRequestBase) -> None:
    """422 naming ``iterations`` when particles x iterations is over :data:`MAX_EVALUATIONS`."""
    from robot.errors import InputError

    n = req.particles * req.iterations
    if n > MAX_EVALUATIONS:
        raise InputError("iterations", req.iterations,
                         f"<= {MAX_EVALUATIONS // req.particles} with {req.particles} particles "
                         f"(particles x iterations <= {MAX_EVALUATIONS})",
                         f"{req.particles} x {req.iterations} = {n} evaluations is more than one "
                         f"request may run ({MAX_EVALUATIONS})")


class HipDesignRequest(DesignRequestBase):
    bounds: HipBoundsIn | None = None


class KneeDesignRequest(DesignRequestBase):
    bounds: KneeBoundsIn | None = None


class DesignOut(Out):
    design: dict[str, float]
    objective_mm: float
    feasible: bool
    margins: dict[str, float]
    metrics: dict[str, float]
    history: list[float]
    iterations: int
    evaluations: int
    seconds: float
    seed: int | None


Lambdas = Annotated[list[Annotated[float, Field(ge=-1e3, le=1e3)]], Field(min_length=6, max_length=6)]


#: Most cells (n_psi x n_theta x n_r) one mean-index request may average (today's 400 x 800).
MAX_INDEX_CELLS = 320_000
#: Most cells one sensitivity request may evaluate (curves x n_points x n_psi x n_theta x n_r).
MAX_SENSITIVITY_CELLS = 45_000

RChoice = Literal["middle", "average"] | Annotated[float, Field(ge=-100, le=100)]


class AnkleMeanRequest(In):
    lambdas: Lambdas = Field(description="lambda1..lambda6 of seed 003 eq. 23 (bounds eq. 24)")
    n_psi: int = Field(40, ge=1, le=400)
    n_theta: int = Field(80, ge=1, le=800)
    r: RChoice = Field("middle", description="where in the lift range the (psi, theta) box is "
                       "taken: 'middle' of eq. 9's range of r (default), 'average' over that "
                       "range (n_r cells), or a translation r in units of a1")
    n_r: int = Field(8, ge=1, le=64, description=f"cells over r for 'average'; n_psi x n_theta x "
                     f"n_r <= {MAX_INDEX_CELLS}")


class AnkleMeanOut(Out):
    mean_index: float
    table2_mean_index: float
    r: float
    r_range: list[float]
    r_reading: str
    r_values: list[float]
    gap_to_table2: float
    gap_to_table2_percent: float


class AnkleSensitivityRequest(In):
    lambdas: Lambdas | None = Field(None, description="the design the curves are taken "
                                    "around (default Table 2)")
    lambda_index: int | None = Field(None, ge=1, le=6, description="one curve (1..6); "
                                     "default all six")
    n_points: int = Field(9, ge=2, le=21)
    r: RChoice = "middle"
    n_r: int = Field(4, ge=1, le=16)
    n_psi: int = Field(20, ge=1, le=40)
    n_theta: int = Field(40, ge=1, le=80)


class SensitivityCurveOut(Out):
    lambda_index: int
    name: str
    values: list[float]
    mean_index: list[float | None]
    f: list[float | None]
    trend: str
    paper_trend: str
    holds: bool
    little_effect_claimed: bool
    span: float | None


class AnkleSensitivityOut(Out):
    base_lambdas: list[float]
    r_reading: str
    curves: list[SensitivityCurveOut]


class AnklePoseRequest(In):
    lambdas: Lambdas
    r: float | None = Field(None, ge=-100, le=100, description="translation in units of a1; "
                            "default the middle of eq. 9's range")
    psi_deg: float = Field(ge=-90, le=90)
    theta_deg: float = Field(ge=-90, le=90)


class AnkleIkOut(Out):
    r: float
    alpha1_deg: float
    q2: float
    alpha3_deg: float
    q4: float


class AnkleIndexOut(Out):
    r: float
    k: float
    case: int
    k_cases: list[float]
    iti: list[float]
    oti: list[float]
    cti: list[float]


class AnkleMapRequest(In):
    lambdas: Lambdas
    n_psi: int = Field(21, ge=2, le=201)
    n_theta: int = Field(41, ge=2, le=401)


class AnkleMapOut(Out):
    psi_deg: list[float]
    theta_deg: list[float]
    k: list[list[float | None]]
