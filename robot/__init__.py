"""Rehab Console numerics: leg, workspace, devices, mechanisms, model, plans, validation;
forward dynamics (``robot.dynamics``), the simulated orthosis (``robot.sim``), device
links and the runtime guard (``robot.links``), runs and traces (``robot.runs``,
``robot.tracking``) and the built-in demonstrations (``robot.demos``).

Nothing here imports the web layer, viser or the database.  Units are SI inside
(metres, radians, seconds, newtons); the REST layer converts at one boundary.
"""

from . import _numba_cache

_numba_cache.use()  # before any compiled pass is loaded: a cache named after their code

from .devices import Device, get_device, list_devices, load_devices  # noqa: E402
from .errors import InputError, RehabError  # noqa: E402
from .leg import Leg, forward_kinematics, inverse_kinematics, make_leg  # noqa: E402

__all__ = [
    "Device",
    "InputError",
    "Leg",
    "RehabError",
    "forward_kinematics",
    "get_device",
    "inverse_kinematics",
    "list_devices",
    "load_devices",
    "make_leg",
]
