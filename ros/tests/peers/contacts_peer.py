"""Subscribes to the node's contact forces, the plate's wrench and the status; pairs the
contact array and the wrench of each window by stamp and reports, per window, the contact
count, the summed contact force (summed in array order, as the node sums) and the wrench."""

import argparse
import time

from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from demeter_types import (
    ContactForceArray, SimStatus, WrenchStamped, bits, emit, participant, qos_keep_all,
    qos_reliable, seconds,
)

ap = argparse.ArgumentParser()
ap.add_argument("--body", default="plate")
ap.add_argument("--windows", type=int, required=True)
ap.add_argument("--timeout", type=float, default=60.0)
a = ap.parse_args()

dp = participant()
contacts = DataReader(dp, Topic(dp, "rt/demeter/contact_forces", ContactForceArray), qos=qos_keep_all())
wrench = DataReader(dp, Topic(dp, f"rt/demeter/bodies/{a.body}/wrench", WrenchStamped), qos=qos_keep_all())
status = DataReader(dp, Topic(dp, "rt/demeter/status", SimStatus), qos=qos_reliable(10, transient=True))
print("peer ready", flush=True)

arrays, wrenches, last_window = {}, {}, 0


def drain(n):
    """Takes what has arrived, keyed by stamp."""
    for m in contacts.take(N=n):
        if isinstance(m, ContactForceArray):
            arrays[(m.header.stamp.sec, m.header.stamp.nanosec)] = m
    for m in wrench.take(N=n):
        if isinstance(m, WrenchStamped):
            wrenches[(m.header.stamp.sec, m.header.stamp.nanosec)] = m


deadline = time.time() + a.timeout
while time.time() < deadline:
    drain(100)
    for m in status.take(N=100):
        if isinstance(m, SimStatus):
            last_window = max(last_window, m.window)
    if last_window >= a.windows and len(arrays) and time.time() > deadline - a.timeout + 1:
        # the node finished: take what is still in flight, then stop
        time.sleep(0.3)
        drain(1000)
        break
    time.sleep(0.005)

rows = []
for k in sorted(set(arrays) & set(wrenches)):
    arr, w = arrays[k], wrenches[k]
    body = arr.bodies.index(a.body)
    fx = fy = fz = 0.0
    n = 0
    for c in arr.contacts:
        if c.body == body:
            fx += c.force.x
            fy += c.force.y
            fz += c.force.z
            n += 1
    f = w.wrench.force
    rows.append({
        "t": seconds(arr.header.stamp), "window": arr.window, "seq": arr.seq, "contacts": n,
        "sum": [bits(fx), bits(fy), bits(fz)], "wrench": [bits(f.x), bits(f.y), bits(f.z)],
    })
emit({"rows": rows, "arrays": len(arrays), "wrenches": len(wrenches), "last_window": last_window})
