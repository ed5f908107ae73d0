"""The ROS 2 message types serialise to the bytes ROS 2 puts on the wire (XCDR1, little
endian), derived here by hand from the message definitions, independent of cyclonedds'
serializer; and the link's DDS writers send exactly those bytes."""

from __future__ import annotations

import struct
import time

import pytest

pytest.importorskip("cyclonedds")

from robot.links.ros2 import msgs  # noqa: E402
from robot.links.ros2.msgs import (  # noqa: E402
    Duration,
    Header,
    JointState,
    JointTrajectory,
    JointTrajectoryPoint,
    Time,
)


class Cdr:
    """XCDR1 by hand: the encapsulation header 00 01 (CDR_LE) 00 00, then every primitive
    aligned to its own size (8 at most) from the start of the body."""

    def __init__(self):
        self.body = bytearray()

    def align(self, n):
        self.body += b"\0" * (-len(self.body) % n)

    def u32(self, v):
        self.align(4)
        self.body += struct.pack("<I", v)

    def i32(self, v):
        self.align(4)
        self.body += struct.pack("<i", v)

    def f64(self, v):
        self.align(8)
        self.body += struct.pack("<d", v)

    def string(self, s):  # uint32 length with the NUL, the bytes, the NUL
        b = s.encode() + b"\0"
        self.u32(len(b))
        self.body += b

    def strings(self, ss):
        self.u32(len(ss))
        for s in ss:
            self.string(s)

    def f64s(self, xs):
        self.u32(len(xs))
        for x in xs:
            self.f64(x)

    def time(self, sec, nanosec):  # builtin_interfaces/Time and Duration: int32, uint32
        self.i32(sec)
        self.u32(nanosec)

    def header(self, sec, nanosec, frame_id):  # std_msgs/Header: Time stamp, string frame_id
        self.time(sec, nanosec)
        self.string(frame_id)

    def bytes(self):
        return b"\x00\x01\x00\x00" + bytes(self.body)


def joint_state_case():
    msg = JointState(Header(Time(1_700_000_000, 123_456_789), "base"),
                     ["hip_joint", "knee_joint", "ankle_joint"],
                     [0.25, -1.5, 0.0], [0.1, -0.2, 0.3], [12.5, -3.25, 0.5])
    c = Cdr()
    c.header(1_700_000_000, 123_456_789, "base")
    c.strings(["hip_joint", "knee_joint", "ankle_joint"])   # string[] name
    c.f64s([0.25, -1.5, 0.0])                               # float64[] position
    c.f64s([0.1, -0.2, 0.3])                                # float64[] velocity
    c.f64s([12.5, -3.25, 0.5])                              # float64[] effort
    return msg, c.bytes()


def joint_trajectory_case():
    pts = [JointTrajectoryPoint([0.5, -1.0], [0.0, 0.125], [1.0, -2.0], [], Duration(0, 0)),
           JointTrajectoryPoint([0.75, -0.5], [0.25, 0.0], [0.0, 0.0], [], Duration(1, 500_000_000))]
    msg = JointTrajectory(Header(Time(42, 7), "console-1"), ["hip_joint", "knee_joint"], pts)
    c = Cdr()
    c.header(42, 7, "console-1")                 # Header header
    c.strings(["hip_joint", "knee_joint"])       # string[] joint_names
    c.u32(2)                                     # JointTrajectoryPoint[] points
    for p, v, a, (s, ns) in (([0.5, -1.0], [0.0, 0.125], [1.0, -2.0], (0, 0)),
                             ([0.75, -0.5], [0.25, 0.0], [0.0, 0.0], (1, 500_000_000))):
        c.f64s(p)          # float64[] positions
        c.f64s(v)          # float64[] velocities
        c.f64s(a)          # float64[] accelerations
        c.f64s([])         # float64[] effort
        c.time(s, ns)      # builtin_interfaces/Duration time_from_start
    return msg, c.bytes()


@pytest.fixture
def dds_settings():
    from robot.links.ros2.settings import parse_ros2_settings
    from tests.ros2_support import fresh_domain, link_overrides

    return parse_ros2_settings(None, overrides=link_overrides(fresh_domain()))


def test_a_joint_state_serialises_to_the_hand_derived_xcdr1_bytes():
    msg, want = joint_state_case()
    assert msg.serialize(use_version_2=False) == want
    # a few landmarks of the layout, checked by position: the header, the padding to 8
    assert want[:4] == b"\x00\x01\x00\x00"
    assert struct.unpack_from("<iI", want, 4) == (1_700_000_000, 123_456_789)
    assert JointState.deserialize(want) == msg


def test_a_joint_trajectory_serialises_to_the_hand_derived_xcdr1_bytes():
    msg, want = joint_trajectory_case()
    assert msg.serialize(use_version_2=False) == want
    assert JointTrajectory.deserialize(want) == msg


def test_the_dds_type_names_are_ros2s():
    assert JointState.__idl_typename__ == "sensor_msgs::msg::dds_::JointState_"
    assert JointTrajectory.__idl_typename__ == "trajectory_msgs::msg::dds_::JointTrajectory_"
    assert JointTrajectoryPoint.__idl_typename__ == \
        "trajectory_msgs::msg::dds_::JointTrajectoryPoint_"
    assert msgs.Bool.__idl_typename__ == "std_msgs::msg::dds_::Bool_"
    assert Header.__idl_typename__ == "std_msgs::msg::dds_::Header_"
    assert Time.__idl_typename__ == "builtin_interfaces::msg::dds_::Time_"
    assert msgs.topic_name("/joint_trajectory_controller/joint_trajectory") == \
        "rt/joint_trajectory_controller/joint_trajectory"


@pytest.mark.dds
@pytest.mark.xdist_group("dds")
def test_the_links_writers_put_those_bytes_on_the_wire(dds_settings):
    """A writer with the link's QoS and a reader in this process: the serialized sample
    the reader takes from DDS is the hand-derived byte string."""
    from cyclonedds._clayer import ddspy_take  # the raw serialized samples of a reader
    from cyclonedds.core import InstanceState, SampleState, ViewState

    from robot.links.ros2.dds import (
        QOS_COMMAND,
        QOS_FEEDBACK_READ,
        QOS_FEEDBACK_WRITE,
        Endpoints,
        open_participant,
    )

    ep = Endpoints(open_participant(dds_settings))
    try:
        for (msg, want), topic, wq, rq in (
                (joint_state_case(), "/cdr_test/joint_states", QOS_FEEDBACK_WRITE, QOS_FEEDBACK_READ),
                (joint_trajectory_case(), "/cdr_test/joint_trajectory", QOS_COMMAND, QOS_COMMAND)):
            w = ep.writer(topic, type(msg), wq)
            r = ep.reader(topic, type(msg), rq)
            deadline = time.monotonic() + 30
            got = []
            while not got and time.monotonic() < deadline:
                w.write(msg)
                time.sleep(0.05)
                got = [d for d, info in ddspy_take(r._ref, SampleState.Any | ViewState.Any
                                                   | InstanceState.Any, 10) if info.valid_data]
            assert got, f"no sample on {topic}"
            assert bytes(got[0]) == want
    finally:
        ep.close()


# -- the fast codec (robot.links.ros2.cdr) against cyclonedds's own ------------------------

from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_f64 = st.floats(allow_nan=False, width=64)
_name = st.text(min_size=0, max_size=12)
_doubles = st.lists(_f64, max_size=4)
_time = st.builds(Time, st.integers(-2**31, 2**31 - 1), st.integers(0, 2**32 - 1))
_header = st.builds(Header, _time, _name)
_point = st.builds(JointTrajectoryPoint, _doubles, _doubles, _doubles, _doubles,
                   st.builds(Duration, st.integers(-2**31, 2**31 - 1), st.integers(0, 2**32 - 1)))


def _generic_bytes(msg) -> bytes:
    from cyclonedds.idl import IdlStruct

    return IdlStruct.serialize(msg, use_version_2=False)


@given(_header, st.lists(_name, max_size=4), st.lists(_point, max_size=6))
def test_the_fast_codec_writes_cyclonedds_bytes_for_any_joint_trajectory(header, names, points):
    """Every field length and alignment phase (empty sequences, odd string lengths, UTF-8):
    the same bytes as cyclonedds's own XCDR1 serializer, and both decoders agree."""
    msg = JointTrajectory(header, names, points)
    want = _generic_bytes(msg)
    got = msg.serialize(use_version_2=False)
    assert got == want
    assert JointTrajectory.deserialize(got) == msg == JointTrajectory.__idl__.deserialize(want)


@given(_header, st.lists(_name, max_size=4), _doubles, _doubles, _doubles)
def test_the_fast_codec_writes_cyclonedds_bytes_for_any_joint_state(header, names, p, v, e):
    msg = JointState(header, names, p, v, e)
    want = _generic_bytes(msg)
    assert msg.serialize(use_version_2=False) == want
    assert JointState.deserialize(want) == msg == JointState.__idl__.deserialize(want)


def test_the_fast_codec_refuses_a_truncated_message():
    msg = JointTrajectory(Header(Time(1, 2), "console"), ["a", "b", "c"],
                          [JointTrajectoryPoint([1.0, 2.0, 3.0], [0.0] * 3, [0.0] * 3, [], Duration(0, 5))])
    data = msg.serialize(use_version_2=False)
    for cut in (8, 20, len(data) - 12):
        with pytest.raises((ValueError, struct.error)):
            JointTrajectory.deserialize(data[:cut])
