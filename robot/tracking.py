"""Tracking results of a run: the trace, its compact encoding, and the error summary.

:class:`Trace` holds, per feedback sample, the time, the planned and measured joint
angles and velocities, the efforts, and the planned and actual end points (forward
kinematics of the angles, seed 001 eq. 1).  Values are held on a fixed grid (the
*resolution* of each column, far finer than the encoders: :data:`RESOLUTION`), so the
encoding is exact: ``Trace.decode(trace.encode()) == trace`` bit for bit.

Encoding (:meth:`Trace.encode`): a 16-byte header (magic ``RCT1``, sample count,
column count), then the integers of every column (value / resolution) as second
differences (``x0, x1 - x0, x_k - 2 x_{k-1} + x_{k-2}``: a smooth signal sampled at
100 Hz leaves a few units), each column in the narrowest of 1, 2, 4 or 8 bytes that
holds it (flagged per column), byte-shuffled (all first bytes, then all second bytes)
and deflated (zlib level 1: the differences make it small; a higher level saves
little and costs seconds an hour).  An hour at 100 Hz is a few MB (the tests and
``bench/bench_sim.py`` measure it).

:func:`summarize` gives per joint the max |error| and RMS (planned - measured), the
end-point error along x and y, and how the run ended (:class:`TrackingSummary`).
"""

from __future__ import annotations

import math
import struct
import threading
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from .leg import Leg
from .motion import JOINT_NAMES

__all__ = ["Trace", "TraceRecorder", "TrackingSummary", "JointError", "summarize",
           "RESOLUTION", "COLUMNS"]

#: (attribute, width, resolution, unit): the trace's columns in encoding order.
COLUMNS: tuple[tuple[str, int, float, str], ...] = (
    ("t_s", 1, 1e-6, "s"),
    ("planned_q_rad", 3, 1e-5, "rad"),
    ("measured_q_rad", 3, 1e-5, "rad"),
    ("planned_qd_rad_s", 3, 1e-4, "rad/s"),
    ("measured_qd_rad_s", 3, 1e-4, "rad/s"),
    ("effort_nm", 3, 1e-2, "N m"),
    ("planned_p_m", 2, 1e-5, "m"),
    ("measured_p_m", 2, 1e-5, "m"),
    ("motion_t_s", 1, 1e-6, "s"),
)
RESOLUTION = {name: res for name, _, res, _ in COLUMNS}
_MAGIC = b"RCT1"
_MAX_ABS = 2.0**52  # integers stay exact in float64


def _fk(leg: Leg, q: np.ndarray) -> np.ndarray:
    h, k = q[:, 0], q[:, 0] + q[:, 1]
    return np.stack([leg.thigh_m * np.cos(h) + leg.crus_m * np.cos(k),
                     leg.thigh_m * np.sin(h) + leg.crus_m * np.sin(k)], axis=-1)


def _grid(a: np.ndarray, res: float) -> np.ndarray:
    q = np.round(np.asarray(a, dtype=float) / res)
    if not np.all(np.isfinite(q)) or np.any(np.abs(q) > _MAX_ABS):
        raise ValueError("trace values must be finite and within range of their resolution")
    return q


@dataclass(frozen=True, eq=False)
class Trace:
    """Per-sample arrays (N,) or (N, k), SI, on the :data:`RESOLUTION` grid (read-only).

    ``t_s`` is the time from the run's first sample; ``motion_t_s`` the time along the
    trajectory at that sample (it stands still while the run is paused).

    Build with :meth:`from_arrays` (which computes the end points from the angles when
    a leg is given and puts every value on its grid)."""

    t_s: np.ndarray
    planned_q_rad: np.ndarray
    measured_q_rad: np.ndarray
    planned_qd_rad_s: np.ndarray
    measured_qd_rad_s: np.ndarray
    effort_nm: np.ndarray
    planned_p_m: np.ndarray
    measured_p_m: np.ndarray
    motion_t_s: np.ndarray | None = None

    def __post_init__(self):
        if self.motion_t_s is None:  # no pause: motion time is the run's time
            object.__setattr__(self, "motion_t_s", np.asarray(self.t_s, dtype=float))
        n = None
        for name, width, res, _ in COLUMNS:
            a = np.asarray(getattr(self, name), dtype=float)
            a = a.reshape(-1) if width == 1 else a.reshape(-1, width)
            n = a.shape[0] if n is None else n
            if a.shape[0] != n:
                raise ValueError(f"trace column {name} has {a.shape[0]} samples, not {n}")
            g = _grid(a, res) * res
            g.flags.writeable = False
            object.__setattr__(self, name, g)

    @classmethod
    def from_arrays(cls, *, t_s, planned_q_rad, measured_q_rad, planned_qd_rad_s,
                    measured_qd_rad_s, effort_nm, leg: Leg | None = None,
                    planned_p_m=None, measured_p_m=None, motion_t_s=None) -> Trace:
        pq = np.asarray(planned_q_rad, dtype=float).reshape(-1, 3)
        mq = np.asarray(measured_q_rad, dtype=float).reshape(-1, 3)
        if planned_p_m is None or measured_p_m is None:
            if leg is None:
                raise ValueError("end points: pass them or the leg to compute them")
            planned_p_m = _fk(leg, pq) if planned_p_m is None else planned_p_m
            measured_p_m = _fk(leg, mq) if measured_p_m is None else measured_p_m
        return cls(np.asarray(t_s, dtype=float), pq, mq, planned_qd_rad_s, measured_qd_rad_s,
                   effort_nm, planned_p_m, measured_p_m, motion_t_s)

    @classmethod
    def empty(cls) -> Trace:
        z1, z2, z3 = np.zeros(0), np.zeros((0, 2)), np.zeros((0, 3))
        return cls(z1, z3, z3, z3, z3, z3, z2, z2, z1)

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    def equals(self, other: Trace) -> bool:
        """Bit-for-bit equality of every column."""
        return all(np.array_equal(getattr(self, n), getattr(other, n)) for n, *_ in COLUMNS)

    __eq__ = equals  # type: ignore[assignment]
    __hash__ = None  # type: ignore[assignment]

    @staticmethod
    def concat(traces: list[Trace]) -> Trace:
        if not traces:
            return Trace.empty()
        return Trace(*(np.concatenate([getattr(t, n) for t in traces]) for n, *_ in COLUMNS))

    # -- encoding ----------------------------------------------------------------------
    def encode(self) -> bytes:
        n = len(self)
        parts, flags = [], bytearray()
        for name, width, res, _ in COLUMNS:
            ints = np.round(getattr(self, name).reshape(n, width) / res).astype(np.int64)
            for j in range(width):
                x = ints[:, j]
                d = x.copy()
                if n > 1:
                    d[1:] = x[1:] - x[:-1]
                if n > 2:
                    d[2:] = x[2:] - 2 * x[1:-1] + x[:-2]
                peak = int(np.abs(d).max()) if n else 0
                size = next(b for b in (1, 2, 4, 8) if peak < 2 ** (8 * b - 1))
                flags.append(size)
                raw = d.astype(f"<i{size}")
                parts.append(raw.view(np.uint8).reshape(n, raw.itemsize).T.tobytes())
        body = zlib.compress(bytes(flags) + b"".join(parts), 1)
        ncols = sum(w for _, w, _, _ in COLUMNS)
        return _MAGIC + struct.pack("<IIi", n, ncols, 0) + body

    @classmethod
    def decode(cls, data: bytes) -> Trace:
        """The inverse of :meth:`encode` (raises ValueError on anything else)."""
        if len(data) < 16 or data[:4] != _MAGIC:
            raise ValueError("not an encoded trace (bad magic)")
        n, ncols, _ = struct.unpack("<IIi", data[4:16])
        want = sum(w for _, w, _, _ in COLUMNS)
        if ncols != want:
            raise ValueError(f"encoded trace has {ncols} columns, expected {want}")
        try:
            raw = zlib.decompress(data[16:])
        except zlib.error as e:
            raise ValueError(f"corrupt trace: {e}") from None
        flags, pos = raw[:ncols], ncols
        cols: dict[str, np.ndarray] = {}
        c = 0
        for name, width, res, _ in COLUMNS:
            out = np.empty((n, width))
            for j in range(width):
                size = flags[c]
                if size not in (1, 2, 4, 8):
                    raise ValueError("corrupt trace: bad column width")
                chunk = np.frombuffer(raw, dtype=np.uint8, count=n * size, offset=pos)
                pos += n * size
                d = chunk.reshape(size, n).T.copy().view(f"<i{size}")
                d = d.reshape(n).astype(np.int64)
                # x0 = d0; the first differences are the prefix sums of d[1:], and x the
                # prefix sums of those from x0
                x = np.empty(n, dtype=np.int64)
                if n:
                    x[0] = d[0]
                    x[1:] = d[0] + np.cumsum(np.cumsum(d[1:]))
                out[:, j] = x * res
                c += 1
            cols[name] = out.reshape(-1) if width == 1 else out
        if pos != len(raw):
            raise ValueError("corrupt trace: trailing bytes")
        return cls(**cols)

    def to_dict(self) -> dict[str, list]:
        """Plain lists (SI)."""
        return {name: getattr(self, name).tolist() for name, *_ in COLUMNS}


class TraceRecorder:
    """A link sink (:meth:`DeviceLink.add_sink`) that keeps the samples of one run.

    ``run_id`` None records whatever is running; samples of other runs are ignored.
    Times are from the run's first sample.  Safe across threads: the link's thread
    appends while another flushes (one lock; a block is in exactly one flush)."""

    def __init__(self, leg: Leg, run_id: int | None = None):
        self.leg = leg
        self.run_id = run_id
        self._lock = threading.Lock()
        self._blocks: list[Any] = []
        self._flushed = 0  # blocks already handed out by flush()
        self._t0: float | None = None

    def __call__(self, block) -> None:
        if block.run_id is None:
            return
        with self._lock:
            if self.run_id is not None and block.run_id != self.run_id:
                return
            if self.run_id is None:
                self.run_id = block.run_id
            if self._t0 is None and len(block):
                self._t0 = float(block.t_s[0])
            self._blocks.append(block)

    def __len__(self) -> int:
        with self._lock:
            blocks = list(self._blocks)
        return sum(len(b) for b in blocks)

    @property
    def t0(self) -> float | None:
        """Device time of the run's first sample (None before it)."""
        return self._t0

    def _trace(self, blocks, t0) -> Trace:
        if not blocks:
            return Trace.empty()
        cat = lambda k: np.concatenate([getattr(b, k) for b in blocks])  # noqa: E731
        return Trace.from_arrays(t_s=cat("t_s") - t0,
                                 planned_q_rad=cat("planned_position_rad"),
                                 measured_q_rad=cat("position_rad"),
                                 planned_qd_rad_s=cat("planned_velocity_rad_s"),
                                 measured_qd_rad_s=cat("velocity_rad_s"),
                                 effort_nm=cat("effort_nm"), leg=self.leg,
                                 motion_t_s=cat("motion_t_s"))

    def trace(self) -> Trace:
        """Every sample recorded so far."""
        with self._lock:
            blocks, t0 = list(self._blocks), self._t0
        return self._trace(blocks, t0)

    def flush(self) -> Trace:
        """The samples since the last flush (times from the run's first sample), for a
        store that appends a run's trace in pieces: ``Trace.concat`` of the pieces is
        :meth:`trace`.  The blocks handed out are taken under the lock, so a block that
        arrives while the piece is being built goes to the next flush."""
        with self._lock:
            blocks, t0 = self._blocks[self._flushed:], self._t0
            self._flushed += len(blocks)
        return self._trace(blocks, t0)


@dataclass(frozen=True)
class JointError:
    max_abs_rad: float
    rms_rad: float
    max_at_s: float


@dataclass(frozen=True)
class TrackingSummary:
    """Errors of a run (planned - measured) and how it ended.

    ``joints``: hip, knee, ankle :class:`JointError`; ``endpoint_x_max_abs_m``,
    ``endpoint_y_max_abs_m`` (and RMS): the end point (forward kinematics of the
    measured angles) against the planned one; ``ended``: ``completed``, ``stopped`` or
    ``guard``; ``fault`` the fault dict; ``repetitions_done`` of ``repetitions``."""

    joints: dict[str, JointError]
    endpoint_x_max_abs_m: float
    endpoint_y_max_abs_m: float
    endpoint_x_rms_m: float
    endpoint_y_rms_m: float
    samples: int
    duration_s: float
    ended: str
    emergency: bool
    fault: dict | None
    repetitions_done: int
    repetitions: int

    def to_dict(self) -> dict[str, Any]:
        return {"joints": {k: {"max_abs_rad": v.max_abs_rad, "rms_rad": v.rms_rad,
                               "max_at_s": v.max_at_s} for k, v in self.joints.items()},
                "endpoint_x_max_abs_m": self.endpoint_x_max_abs_m,
                "endpoint_y_max_abs_m": self.endpoint_y_max_abs_m,
                "endpoint_x_rms_m": self.endpoint_x_rms_m,
                "endpoint_y_rms_m": self.endpoint_y_rms_m,
                "samples": self.samples, "duration_s": self.duration_s, "ended": self.ended,
                "emergency": self.emergency, "fault": self.fault,
                "repetitions_done": self.repetitions_done, "repetitions": self.repetitions}


def summarize(trace: Trace, outcome=None) -> TrackingSummary:
    """The :class:`TrackingSummary` of a trace (and the link's
    :class:`~robot.links.base.RunOutcome`, for how it ended)."""
    n = len(trace)
    err = trace.planned_q_rad - trace.measured_q_rad
    perr = trace.measured_p_m - trace.planned_p_m
    joints = {}
    for j, name in enumerate(JOINT_NAMES):
        if n:
            a = np.abs(err[:, j])
            i = int(np.argmax(a))
            joints[name] = JointError(float(a[i]), float(np.sqrt(np.mean(err[:, j] ** 2))),
                                      float(trace.t_s[i]))
        else:
            joints[name] = JointError(math.nan, math.nan, math.nan)
    mx = np.abs(perr).max(axis=0) if n else np.full(2, math.nan)
    rms = np.sqrt(np.mean(perr**2, axis=0)) if n else np.full(2, math.nan)
    o = outcome
    return TrackingSummary(joints, float(mx[0]), float(mx[1]), float(rms[0]), float(rms[1]), n,
                           float(trace.t_s[-1]) if n else 0.0,
                           o.ended if o else "completed", bool(o.emergency) if o else False,
                           None if o is None or o.fault is None else o.fault.to_dict(),
                           o.repetitions_done if o else 0, o.repetitions if o else 0)
