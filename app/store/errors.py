"""What the store refuses: :class:`NotFoundError` (404) and :class:`ConflictError` (409)."""

from __future__ import annotations

from typing import Any


class StoreError(Exception):
    """Base of what the store refuses."""


class NotFoundError(StoreError):
    """No such record: ``what`` is ``"patient"``, ``"plan"`` or ``"session"``."""

    def __init__(self, what: str, id: int | None = None):
        self.what = what
        self.id = id
        super().__init__(f"{what} not found")


class ConflictError(StoreError):
    """The request contradicts what is stored (a taken code, an outdated version)."""

    def __init__(self, field: str, value: Any, allowed: str, reason: str, *,
                 code: str = "conflict", params: dict[str, Any] | None = None):
        self.field = field
        self.value = value
        self.allowed = allowed
        self.reason = reason
        self.code = code  # the error item's machine reason (app.api_errors.REASONS)
        self.params = dict(params or {})
        super().__init__(f"{reason}; allowed: {allowed}")

    def to_dict(self) -> dict[str, Any]:
        return {"field": self.field, "value": self.value, "allowed": self.allowed,
                "msg": str(self)}
