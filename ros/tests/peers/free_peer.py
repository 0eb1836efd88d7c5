"""Free mode with an external clock and the standard command topics: the node may only step
as far as the clock this peer publishes; a PoseStamped/TwistStamped command moves the plate
from the next window on; a command stamped too far in the past is ignored as stale."""

import argparse
import time

from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.core import Policy, Qos

from demeter_types import (
    Clock, CouplingStep, Header, Point, Pose, SimStatus, Time, Twist, Vector3, emit,
    participant, qos_keep_all, qos_reliable,
)
from dataclasses import dataclass, field
from cyclonedds.idl import IdlStruct
import cyclonedds.idl.annotations as annotate
from demeter_types import rostype


@dataclass
@annotate.final
class PoseStamped(IdlStruct, typename=rostype("geometry_msgs", "PoseStamped")):
    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


@dataclass
@annotate.final
class TwistStamped(IdlStruct, typename=rostype("geometry_msgs", "TwistStamped")):
    header: Header = field(default_factory=Header)
    twist: Twist = field(default_factory=Twist)


ap = argparse.ArgumentParser()
ap.add_argument("--h", type=float, default=2e-4)
ap.add_argument("--timeout", type=float, default=60.0)
a = ap.parse_args()

dp = participant()
best_effort = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1))
clock_w = DataWriter(dp, Topic(dp, "rt/clock", Clock), qos=best_effort)
pose_w = DataWriter(dp, Topic(dp, "rt/demeter/bodies/plate/cmd_pose", PoseStamped), qos=qos_reliable(10))
twist_w = DataWriter(dp, Topic(dp, "rt/demeter/bodies/plate/cmd_twist", TwistStamped), qos=qos_reliable(10))
reply_r = DataReader(dp, Topic(dp, "rt/demeter/step_reply", CouplingStep), qos=qos_keep_all())
status_r = DataReader(dp, Topic(dp, "rt/demeter/status", SimStatus), qos=qos_reliable(10, transient=True))

deadline = time.time() + a.timeout
status = None
replies = {}


def stamp(t):
    ns = round(t * 1e9)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def pump():
    global status
    for s in status_r.take(N=100):
        if isinstance(s, SimStatus):
            status = s
    for r in reply_r.take(N=100):
        if isinstance(r, CouplingStep):
            replies[r.window] = r


def wait_for(pred, what):
    while time.time() < deadline:
        pump()
        if pred():
            return
        time.sleep(0.005)
    emit({"error": f"timed out waiting for {what}"})
    raise SystemExit(1)


wait_for(lambda: status is not None, "the node's status")
while not (pose_w.get_matched_subscriptions() and twist_w.get_matched_subscriptions()
           and clock_w.get_matched_subscriptions()) and time.time() < deadline:
    time.sleep(0.01)
time.sleep(0.2)
held_at_start = status.window

# the clock lets the node run 10 windows; it must stop there
clock_w.write(Clock(clock=stamp(10 * a.h)))
wait_for(lambda: status.window >= 10 and 9 in replies, "10 windows")
time.sleep(0.5)
pump()
held_at_10 = status.window

# a stale command (stamped 1 s before the simulation) must be ignored
pose_w.write(PoseStamped(header=Header(stamp=stamp(0.0), frame_id="world"),
                         pose=Pose(position=Point(x=0.025, y=0.025, z=-0.003))))
time.sleep(0.3)
# the real command: lift the plate 0.01 mm and hold it there
twist_w.write(TwistStamped(header=Header(stamp=stamp(10 * a.h), frame_id="world"), twist=Twist()))
pose_w.write(PoseStamped(header=Header(stamp=stamp(10 * a.h), frame_id="world"),
                         pose=Pose(position=Point(x=0.025, y=0.025, z=-0.00499))))
time.sleep(0.3)
clock_w.write(Clock(clock=stamp(20 * a.h)))
wait_for(lambda: status.window >= 20 and 19 in replies, "20 windows")
pump()

emit({
    "held_at_start": held_at_start, "held_at_10": held_at_10, "final_window": status.window,
    "z": {str(w): replies[w].bodies[0].pose.position.z for w in sorted(replies)},
    "stale": status.inputs_stale, "received": status.inputs_received,
})
