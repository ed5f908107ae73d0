"""A direct XCDR1 little-endian codec for the two large messages (JointTrajectory,
JointState), with :mod:`struct` over whole arrays.

cyclonedds's Python serializer walks every field of every point in Python: a 150-point
JointTrajectory (one stream message) took ~12 ms to serialize and ~10 ms to deserialize
here, holding the GIL, every ``stream_period_s`` on the console and on the robot; the
robot's physics loop and the console's receiver waited for it (the feedback latency's
tail).  This codec writes the same bytes (``tests/robot/test_ros2_cdr.py`` checks them
against cyclonedds's own serializer and against the hand-derived layout) in a fraction
of that.  Layout (XCDR1, "CDR_LE"): the header ``00 01 00 00``, then each field aligned
to its size (8 at most) counted from after the header; a string is its UTF-8 bytes with
a NUL, after a uint32 length that counts the NUL; a sequence is a uint32 count, then its
elements (a double aligned to 8 only when there is one).
"""

from __future__ import annotations

import functools
import struct

__all__ = ["encode_trajectory", "decode_trajectory", "encode_joint_state", "decode_joint_state",
           "HEADER_LE"]

HEADER_LE = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")
_TIME = struct.Struct("<iI")


class _Writer:
    """Collects one struct format and its values (explicit pad bytes: ``<`` packs
    unaligned), packed once at the end."""

    __slots__ = ("fmt", "vals", "off")

    def __init__(self):
        self.fmt: list[str] = ["<"]
        self.vals: list = []
        self.off = 0  # bytes after the encapsulation header

    def align(self, n: int) -> None:
        pad = -self.off % n
        if pad:
            self.fmt.append(f"{pad}x")
            self.off += pad

    def u32(self, v: int) -> None:
        self.align(4)
        self.fmt.append("I")
        self.vals.append(v)
        self.off += 4

    def time(self, sec: int, nanosec: int) -> None:
        self.align(4)
        self.fmt.append("iI")
        self.vals += (sec, nanosec)
        self.off += 8

    def string(self, s: str) -> None:
        e = s.encode("utf-8") + b"\0"
        self.u32(len(e))
        self.fmt.append(f"{len(e)}s")
        self.vals.append(e)
        self.off += len(e)

    def strings(self, xs) -> None:
        self.u32(len(xs))
        for x in xs:
            self.string(x)

    def doubles(self, xs) -> None:
        n = len(xs)
        self.u32(n)
        if n:
            self.align(8)
            self.fmt.append(f"{n}d")
            self.vals += xs
            self.off += 8 * n

    def bytes(self) -> bytes:
        return HEADER_LE + struct.pack("".join(self.fmt), *self.vals)


@functools.lru_cache(maxsize=64)
def _doubles(n: int) -> struct.Struct:
    return struct.Struct(f"<{n}d")


class _Reader:
    __slots__ = ("d", "i")

    def __init__(self, data: bytes):
        self.d = data
        self.i = 4

    def align(self, n: int) -> None:
        self.i += -(self.i - 4) % n

    def u32(self) -> int:
        self.align(4)
        v = _U32.unpack_from(self.d, self.i)[0]
        self.i += 4
        return v

    def time(self) -> tuple[int, int]:
        self.align(4)
        v = _TIME.unpack_from(self.d, self.i)
        self.i += 8
        return v

    def string(self) -> str:
        n = self.u32()
        if n == 0 or self.i + n > len(self.d) or self.d[self.i + n - 1] != 0:
            raise ValueError("malformed CDR string")
        s = bytes(self.d[self.i:self.i + n - 1]).decode("utf-8")
        self.i += n
        return s

    def strings(self) -> list[str]:
        n = self.u32()
        if n > len(self.d):
            raise ValueError("malformed CDR sequence")
        return [self.string() for _ in range(n)]

    def doubles(self) -> list[float]:
        n = self.u32()
        if not n:
            return []
        self.align(8)
        if self.i + 8 * n > len(self.d):
            raise ValueError("malformed CDR sequence")
        v = list(_doubles(n).unpack_from(self.d, self.i))
        self.i += 8 * n
        return v


def _header(w: _Writer, h) -> None:
    w.time(h.stamp.sec, h.stamp.nanosec)
    w.string(h.frame_id)


def encode_trajectory(m) -> bytes:
    """``trajectory_msgs/JointTrajectory`` ``m`` (:class:`.msgs.JointTrajectory`) as XCDR1 LE."""
    w = _Writer()
    _header(w, m.header)
    w.strings(m.joint_names)
    w.u32(len(m.points))
    for p in m.points:
        w.doubles(p.positions)
        w.doubles(p.velocities)
        w.doubles(p.accelerations)
        w.doubles(p.effort)
        w.time(p.time_from_start.sec, p.time_from_start.nanosec)
    return w.bytes()


def decode_trajectory(data: bytes, cls):
    """The inverse of :func:`encode_trajectory` (``cls``: :class:`.msgs.JointTrajectory`)."""
    from .msgs import Duration, Header, JointTrajectoryPoint, Time

    r = _Reader(data)
    sec, ns = r.time()
    header = Header(Time(sec, ns), r.string())
    names = r.strings()
    n = r.u32()
    if n > len(data):
        raise ValueError("malformed CDR sequence")
    pts = []
    for _ in range(n):
        pos, vel, acc, eff = r.doubles(), r.doubles(), r.doubles(), r.doubles()
        sec, ns = r.time()
        pts.append(JointTrajectoryPoint(pos, vel, acc, eff, Duration(sec, ns)))
    return cls(header, names, pts)


def encode_joint_state(m) -> bytes:
    """``sensor_msgs/JointState`` ``m`` as XCDR1 LE."""
    w = _Writer()
    _header(w, m.header)
    w.strings(m.name)
    w.doubles(m.position)
    w.doubles(m.velocity)
    w.doubles(m.effort)
    return w.bytes()


def decode_joint_state(data: bytes, cls):
    from .msgs import Header, Time

    r = _Reader(data)
    sec, ns = r.time()
    header = Header(Time(sec, ns), r.string())
    return cls(header, r.strings(), r.doubles(), r.doubles(), r.doubles())
