"""Path and query parameters that several route modules take (one definition, so their
bounds cannot disagree), and the documented 404 of a patient's resources."""

from __future__ import annotations

from datetime import date
from typing import Annotated

from fastapi import Path, Query

from .store_schemas import MAX_ID, NotFoundOut

__all__ = ["PatientId", "DateFrom", "DateTo", "PATIENT_NOT_FOUND"]

PatientId = Annotated[int, Path(ge=1, le=MAX_ID, description="patient id")]

#: the answer of an unknown patient (or plan of it)
PATIENT_NOT_FOUND = {404: {"model": NotFoundOut, "description": "no such patient"}}

DateFrom = Annotated[date | None, Query(alias="from", ge=date(1900, 1, 1), le=date(9999, 12, 31),
                                        description="first day (YYYY-MM-DD), inclusive")]
DateTo = Annotated[date | None, Query(alias="to", ge=date(1900, 1, 1), le=date(9999, 12, 31),
                                      description="last day (YYYY-MM-DD), inclusive")]
