"""Subscribes to every topic the node publishes while it records them, then reads the
recording back with the independent MCAP ROS 2 reader (mcap-ros2-support, which decodes
with the .msg schemas embedded in the file) and compares, message by message, what came over
DDS with what the file holds."""

import argparse
import dataclasses
import math
import time

from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from demeter_types import (
    Clock, ContactForceArray, CouplingStep, SimStatus, WrenchStamped, emit, participant,
    qos_keep_all, qos_reliable,
)

ap = argparse.ArgumentParser()
ap.add_argument("--mcap", required=True)
ap.add_argument("--windows", type=int, required=True)
ap.add_argument("--body", default="plate")
ap.add_argument("--timeout", type=float, default=60.0)
a = ap.parse_args()

dp = participant()
from cyclonedds.core import Policy, Qos

best_effort = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1000))
topics = {
    "/demeter/contact_forces": (ContactForceArray, qos_keep_all()),
    f"/demeter/bodies/{a.body}/wrench": (WrenchStamped, qos_keep_all()),
    "/demeter/step_reply": (CouplingStep, qos_keep_all()),
    "/demeter/status": (SimStatus, qos_keep_all()),
    "/clock": (Clock, best_effort),
}
readers = {t: DataReader(dp, Topic(dp, "rt" + t, ty), qos=q) for t, (ty, q) in topics.items()}
print("peer ready", flush=True)


def key(topic, m):
    if hasattr(m, "seq"):
        return m.seq
    st = m.clock if topic == "/clock" else m.header.stamp
    return (st.sec, st.nanosec)


received = {t: {} for t in topics}
deadline = time.time() + a.timeout
done_at = None
while time.time() < deadline:
    for t, r in readers.items():
        for m in r.take(N=256):
            if isinstance(m, topics[t][0]):
                received[t][key(t, m)] = m
    final = [s for s in received["/demeter/status"].values() if s.window >= a.windows]
    if final and done_at is None:
        done_at = time.time()
    if done_at is not None and time.time() - done_at > 1.0:
        break
    time.sleep(0.002)
time.sleep(1.0)  # the node closes the recording after it lingers


def plain(x):
    """A message as nested plain values, from a cyclonedds dataclass or an mcap_ros2 object."""
    if dataclasses.is_dataclass(x):
        return {f.name: plain(getattr(x, f.name)) for f in dataclasses.fields(x)}
    if hasattr(x, "__slots__") and not isinstance(x, (str, bytes)):
        return {k: plain(getattr(x, k)) for k in x.__slots__}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    if isinstance(x, bytes):
        return list(x)
    return x


from mcap_ros2.reader import read_ros2_messages

recorded = {t: {} for t in topics}
schemas = set()
for m in read_ros2_messages(a.mcap):
    t = m.channel.topic
    schemas.add(m.schema.name)
    if t in recorded:
        recorded[t][key(t, m.ros_msg)] = m.ros_msg

first = recorded["/demeter/contact_forces"].get(min(recorded["/demeter/contact_forces"], default=None))
sample = plain(first) if first is not None else {}
# a second independent reader: rosbags (the pure-Python rosbag2 reader), which builds its
# types from the same embedded definitions
from pathlib import Path

from rosbags.highlevel import AnyReader


def plain_rb(x):
    """A rosbags message as nested plain values (its constants and type tag left out)."""
    if dataclasses.is_dataclass(x):
        return {f.name: plain_rb(getattr(x, f.name)) for f in dataclasses.fields(x)
                if not f.name.isupper() and not f.name.startswith("__")}
    if isinstance(x, (list, tuple)):
        return [plain_rb(v) for v in x]
    return x


rosbags_read = {t: {} for t in topics}
with AnyReader([Path(a.mcap)]) as reader:
    for con, _, raw in reader.messages():
        if con.topic in rosbags_read and con.topic != "/clock":
            m = reader.deserialize(raw, con.msgtype)
            rosbags_read[con.topic][key(con.topic, m)] = m
report_rb = {}
for t in topics:
    if t == "/clock":
        continue
    dds, rb = received[t], rosbags_read[t]
    common = set(dds) & set(rb)
    report_rb[t] = {
        "read": len(rb), "compared": len(common),
        "mismatched": sum(plain(dds[k]) != plain_rb(rb[k]) for k in common),
    }

clouds = [m for m in read_ros2_messages(a.mcap) if m.channel.topic == "/demeter/particles"]
cloud = clouds[0].ros_msg if clouds else None
report = {
    "schemas": sorted(schemas), "topics": {}, "rosbags": report_rb,
    "clouds": len(clouds),
    "cloud_width": cloud.width if cloud else None,
    "cloud_bytes": len(cloud.data) if cloud else None,
    "cloud_fields": [f.name for f in cloud.fields] if cloud else None,
    # what the comparison saw of one message, so that the test can tell it compared data
    "sample_contacts": len(sample.get("contacts", [])),
    "sample_force_z": sample["contacts"][0]["force"]["z"] if sample.get("contacts") else None,
}
for t in topics:
    dds, rec = received[t], recorded[t]
    common = set(dds) & set(rec)
    mismatched = [k for k in common if plain(dds[k]) != plain(rec[k])]
    report["topics"][t] = {
        "received": len(dds), "recorded": len(rec), "compared": len(common),
        "mismatched": len(mismatched), "received_not_recorded": len(set(dds) - set(rec)),
    }
emit(report)
