"""The ROS 2 messages the link speaks, as DDS types (no ROS installation needed).

ROS 2 maps a message ``pkg/msg/Name`` to the DDS type ``pkg::msg::dds_::Name_`` and a
topic ``/name`` to the DDS topic ``rt/name``; its RMW (rmw_cyclonedds_cpp) writes the
samples in XCDR1 ("CDR_LE": the 4-byte encapsulation header ``00 01 00 00``, then the
fields in order, each aligned to its size, 8 at most, counted from after the header).
The layouts below follow the message definitions field for field:

* ``builtin_interfaces/Time``: ``int32 sec, uint32 nanosec``; ``Duration`` the same;
* ``std_msgs/Header``: ``Time stamp, string frame_id``;
* ``std_msgs/Bool``: ``bool data``; ``std_msgs/String``: ``string data``;
* ``sensor_msgs/JointState``: ``Header header, string[] name, float64[] position,
  float64[] velocity, float64[] effort``;
* ``trajectory_msgs/JointTrajectoryPoint``: ``float64[] positions, velocities,
  accelerations, effort, Duration time_from_start``;
* ``trajectory_msgs/JointTrajectory``: ``Header header, string[] joint_names,
  JointTrajectoryPoint[] points``.

:data:`XCDR1` is the QoS every reader and writer of the link uses, so what goes on the
wire is the layout above (tests/robot/test_ros2_cdr.py checks it byte for byte).
"""

# no "from __future__ import annotations": cyclonedds resolves the field types at run time
import os
from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct
from cyclonedds.idl._support import Endianness
from cyclonedds.idl.types import float64, int32, sequence, uint32
from cyclonedds.qos import Policy

from .cdr import HEADER_LE, decode_joint_state, decode_trajectory, encode_joint_state, encode_trajectory

__all__ = ["Time", "Duration", "Header", "Bool", "String", "JointState", "JointTrajectoryPoint",
           "JointTrajectory", "XCDR1", "topic_name", "stamp_ns", "time_of_ns", "duration_of_s",
           "duration_s", "use_fast_codec"]

#: Data representation policy: XCDR1 only (what ROS 2 writes and reads).
XCDR1 = Policy.DataRepresentation(use_cdrv0_representation=True)


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class Duration(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class Bool(IdlStruct, typename="std_msgs::msg::dds_::Bool_"):
    data: bool = False


@dataclass
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str = ""


def _fast(encode, decode):
    """serialize/deserialize through :mod:`.cdr` for XCDR1 little endian (what every
    reader and writer of the link uses), cyclonedds's own codec for anything else."""

    def serialize(self, buffer=None, endianness=None, use_version_2=None):
        if buffer is None and endianness in (None, Endianness.Little) and use_version_2 is False:
            return encode(self)
        return IdlStruct.serialize(self, buffer=buffer, endianness=endianness,
                                   use_version_2=use_version_2)

    def deserialize(cls, data, has_header=True, use_version_2=None):
        if has_header and use_version_2 is None and bytes(data[:4]) == HEADER_LE:
            return decode(data, cls)
        return cls.__idl__.deserialize(data, has_header=has_header, use_version_2=use_version_2)

    return serialize, classmethod(deserialize)


@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header = field(default_factory=Header)
    name: sequence[str] = field(default_factory=list)
    position: sequence[float64] = field(default_factory=list)
    velocity: sequence[float64] = field(default_factory=list)
    effort: sequence[float64] = field(default_factory=list)


@dataclass
class JointTrajectoryPoint(IdlStruct, typename="trajectory_msgs::msg::dds_::JointTrajectoryPoint_"):
    positions: sequence[float64] = field(default_factory=list)
    velocities: sequence[float64] = field(default_factory=list)
    accelerations: sequence[float64] = field(default_factory=list)
    effort: sequence[float64] = field(default_factory=list)
    time_from_start: Duration = field(default_factory=Duration)


@dataclass
class JointTrajectory(IdlStruct, typename="trajectory_msgs::msg::dds_::JointTrajectory_"):
    header: Header = field(default_factory=Header)
    joint_names: sequence[str] = field(default_factory=list)
    points: sequence[JointTrajectoryPoint] = field(default_factory=list)


def use_fast_codec(on: bool = True) -> None:
    """JointState and JointTrajectory through :mod:`.cdr` (the default: the same bytes,
    several times faster) or, ``on=False``, through cyclonedds's own serializer.  The
    environment variable ``REHAB_CONSOLE_ROS2_CDR=cyclonedds`` chooses the latter at import
    (``python -m bench ros2`` measures both side by side)."""
    for cls, enc, dec in ((JointState, encode_joint_state, decode_joint_state),
                          (JointTrajectory, encode_trajectory, decode_trajectory)):
        if on:
            cls.serialize, cls.deserialize = _fast(enc, dec)
        else:
            cls.serialize = IdlStruct.serialize
            cls.deserialize = classmethod(IdlStruct.deserialize.__func__)


use_fast_codec(os.environ.get("REHAB_CONSOLE_ROS2_CDR", "fast") != "cyclonedds")


def topic_name(ros_name: str) -> str:
    """The DDS topic of a ROS 2 topic name: ``/joint_states`` -> ``rt/joint_states``."""
    return "rt/" + ros_name.lstrip("/")


def stamp_ns(t: Time) -> int:
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def time_of_ns(ns: int) -> Time:
    ns = int(ns)
    return Time(ns // 1_000_000_000, ns % 1_000_000_000)


def duration_of_s(s: float) -> Duration:
    ns = int(round(float(s) * 1e9))
    return Duration(ns // 1_000_000_000, ns % 1_000_000_000)


def duration_s(d: Duration) -> float:
    return int(d.sec) + int(d.nanosec) * 1e-9
