"""Cyclone DDS (IDL) mirrors of the ROS 2 messages Demeter uses, written from the .msg files
in msgs/msg and ROS 2's common_interfaces, plus helpers shared by the test peers."""

import json
import os
import struct
import sys
from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct
import cyclonedds.idl.annotations as annotate
import cyclonedds.idl.types as types


def rostype(pkg, name):
    return f"{pkg}::msg::dds_::{name}_"


@dataclass
@annotate.final
class Time(IdlStruct, typename=rostype("builtin_interfaces", "Time")):
    sec: types.int32 = 0
    nanosec: types.uint32 = 0


@dataclass
@annotate.final
class Header(IdlStruct, typename=rostype("std_msgs", "Header")):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
@annotate.final
class Vector3(IdlStruct, typename=rostype("geometry_msgs", "Vector3")):
    x: types.float64 = 0.0
    y: types.float64 = 0.0
    z: types.float64 = 0.0


@dataclass
@annotate.final
class Point(IdlStruct, typename=rostype("geometry_msgs", "Point")):
    x: types.float64 = 0.0
    y: types.float64 = 0.0
    z: types.float64 = 0.0


@dataclass
@annotate.final
class Quaternion(IdlStruct, typename=rostype("geometry_msgs", "Quaternion")):
    x: types.float64 = 0.0
    y: types.float64 = 0.0
    z: types.float64 = 0.0
    w: types.float64 = 1.0


@dataclass
@annotate.final
class Pose(IdlStruct, typename=rostype("geometry_msgs", "Pose")):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
@annotate.final
class Twist(IdlStruct, typename=rostype("geometry_msgs", "Twist")):
    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
@annotate.final
class Wrench(IdlStruct, typename=rostype("geometry_msgs", "Wrench")):
    force: Vector3 = field(default_factory=Vector3)
    torque: Vector3 = field(default_factory=Vector3)


@dataclass
@annotate.final
class WrenchStamped(IdlStruct, typename=rostype("geometry_msgs", "WrenchStamped")):
    header: Header = field(default_factory=Header)
    wrench: Wrench = field(default_factory=Wrench)


@dataclass
@annotate.final
class Clock(IdlStruct, typename=rostype("rosgraph_msgs", "Clock")):
    clock: Time = field(default_factory=Time)


@dataclass
@annotate.final
class ContactForce(IdlStruct, typename=rostype("demeter_msgs", "ContactForce")):
    particle_id: types.uint64 = 0
    body: types.uint32 = 0
    point: Point = field(default_factory=Point)
    force: Vector3 = field(default_factory=Vector3)
    overlap: types.float64 = 0.0


@dataclass
@annotate.final
class ContactForceArray(IdlStruct, typename=rostype("demeter_msgs", "ContactForceArray")):
    header: Header = field(default_factory=Header)
    seq: types.uint64 = 0
    window: types.uint64 = 0
    bodies: types.sequence[str] = field(default_factory=list)
    contacts: types.sequence[ContactForce] = field(default_factory=list)


@dataclass
@annotate.final
class BodyCoupling(IdlStruct, typename=rostype("demeter_msgs", "BodyCoupling")):
    body: str = ""
    pose: Pose = field(default_factory=Pose)
    twist: Twist = field(default_factory=Twist)
    wrench: Wrench = field(default_factory=Wrench)
    contacts: types.uint32 = 0


@dataclass
@annotate.final
class BeltSpeed(IdlStruct, typename=rostype("demeter_msgs", "BeltSpeed")):
    name: str = ""
    speed: types.float64 = 0.0


@dataclass
@annotate.final
class CouplingStep(IdlStruct, typename=rostype("demeter_msgs", "CouplingStep")):
    header: Header = field(default_factory=Header)
    seq: types.uint64 = 0
    window: types.uint64 = 0
    status: types.uint8 = 0
    message: str = ""
    bodies: types.sequence[BodyCoupling] = field(default_factory=list)
    belts: types.sequence[BeltSpeed] = field(default_factory=list)


@dataclass
@annotate.final
class SimStatus(IdlStruct, typename=rostype("demeter_msgs", "SimStatus")):
    header: Header = field(default_factory=Header)
    seq: types.uint64 = 0
    window: types.uint64 = 0
    mode: types.uint8 = 0
    particles: types.uint32 = 0
    contacts: types.uint32 = 0
    kinetic_energy: types.float64 = 0.0
    real_time_factor: types.float64 = 0.0
    inputs_received: types.uint64 = 0
    inputs_lost: types.uint64 = 0
    inputs_duplicated: types.uint64 = 0
    inputs_stale: types.uint64 = 0
    inputs_rejected: types.uint64 = 0
    level: types.uint8 = 0
    message: str = ""


def bits(x):
    """The IEEE-754 bits of a float, so that JSON carries it exactly."""
    return struct.unpack("<Q", struct.pack("<d", float(x)))[0]


def seconds(t):
    return t.sec + t.nanosec * 1e-9


def participant():
    """A domain participant on ROS_DOMAIN_ID, loopback only (CYCLONEDDS_URI must point at
    cyclonedds.xml)."""
    from cyclonedds.domain import DomainParticipant

    if "CYCLONEDDS_URI" not in os.environ:
        sys.exit("CYCLONEDDS_URI is not set: the peer must be bound to loopback")
    return DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0")))


def qos_reliable(depth=100, transient=False):
    from cyclonedds.core import Policy, Qos
    from cyclonedds.util import duration

    d = Policy.Durability.TransientLocal if transient else Policy.Durability.Volatile
    return Qos(
        Policy.Reliability.Reliable(duration(seconds=1)),
        d,
        Policy.History.KeepLast(depth),
    )


def qos_keep_all():
    from cyclonedds.core import Policy, Qos
    from cyclonedds.util import duration

    return Qos(
        Policy.Reliability.Reliable(duration(seconds=1)),
        Policy.Durability.Volatile,
        Policy.History.KeepAll,
    )


def emit(obj):
    """The peer's result: one JSON line on stdout."""
    print("RESULT " + json.dumps(obj), flush=True)
