"""Drives the plate in lockstep over DDS: for each window sends a CouplingStep request with
the plate's pose and twist and waits for the reply of the same window; resends a request
that got no reply within the resend time (the node answers a repeat with the stored reply,
never steps twice). Reports every command and reply bit-exactly, the round-trip latencies,
and whether any window was missed or duplicated.

--start: first window (a second peer continues where a dead one stopped: it reads the
  node's window from the transient-local status);
--die-after K: SIGKILL itself after K windows (a peer that dies mid-run);
--bad: before the first window, send malformed requests (NaN pose, unknown body, wrong
  window) and check each is rejected with a status message."""

import argparse
import json
import math
import os
import signal
import time

from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from demeter_types import (
    BodyCoupling, CouplingStep, Header, Point, Pose, SimStatus, Time, Twist, Vector3, bits,
    emit, participant, qos_reliable,
)
from motion import command

ap = argparse.ArgumentParser()
ap.add_argument("--windows", type=int, required=True)
ap.add_argument("--h", type=float, default=2e-4)
ap.add_argument("--continue-run", action="store_true")
ap.add_argument("--die-after", type=int, default=0)
ap.add_argument("--bad", action="store_true")
ap.add_argument("--timeout", type=float, default=60.0)
a = ap.parse_args()

dp = participant()
req_w = DataWriter(dp, Topic(dp, "rt/demeter/step_request", CouplingStep), qos=qos_reliable())
rep_r = DataReader(dp, Topic(dp, "rt/demeter/step_reply", CouplingStep), qos=qos_reliable())
st_r = DataReader(dp, Topic(dp, "rt/demeter/status", SimStatus), qos=qos_reliable(10, transient=True))
seq = 0


def stamp(t):
    ns = round(t * 1e9)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def request(window, body="plate", pose=None, vel=None, q=(0.0, 0.0, 0.0, 1.0)):
    global seq
    (x, y, z), (vx, vy, vz) = command(window, a.h)
    if pose is not None:
        x, y, z = pose
    if vel is not None:
        vx, vy, vz = vel
    m = CouplingStep(
        header=Header(stamp=stamp(window * a.h), frame_id="world"), seq=seq, window=window,
        bodies=[BodyCoupling(
            body=body,
            pose=Pose(position=Point(x=x, y=y, z=z)),
            twist=Twist(linear=Vector3(x=vx, y=vy, z=vz)),
        )],
        belts=[],
    )
    seq += 1
    m.bodies[0].pose.orientation.x, m.bodies[0].pose.orientation.y = q[0], q[1]
    m.bodies[0].pose.orientation.z, m.bodies[0].pose.orientation.w = q[2], q[3]
    return m


# wait for the node: its transient-local status says it is up and which window is next
deadline = time.time() + a.timeout
start = None
while start is None and time.time() < deadline:
    for s in st_r.take(N=100):
        if isinstance(s, SimStatus):
            start = s.window
    time.sleep(0.01)
if start is None:
    emit({"error": "no status from the node"})
    raise SystemExit(1)
if not a.continue_run and start != 0:
    emit({"error": f"node is at window {start}, expected 0"})
    raise SystemExit(1)
# let our request writer be discovered before the first request
while not req_w.get_matched_subscriptions() and time.time() < deadline:
    time.sleep(0.01)
time.sleep(0.2)

rejections = []
if a.bad:
    w = start
    before = None
    for s in st_r.take(N=100):
        if isinstance(s, SimStatus):
            before = s
    tests = [
        ("nan pose", request(w, pose=(math.nan, 0.025, -0.005))),
        ("unknown body", request(w, body="no_such_body")),
        ("not a unit quaternion", request(w, q=(0.0, 0.0, 0.5, 0.5))),
        ("wrong window", request(w + 7)),
    ]
    for k, (what, m) in enumerate(tests):
        req_w.write(m)
        reply = counted = None
        t_end = time.time() + 5
        while (reply is None or counted is None) and time.time() < t_end:
            for r in rep_r.take(N=100):
                if isinstance(r, CouplingStep) and r.window == m.window:
                    reply = r
            for s in st_r.take(N=100):
                # the status that counts this rejection
                if isinstance(s, SimStatus) and s.inputs_rejected >= k + 1 and counted is None:
                    counted = s
            time.sleep(0.002)
        rejections.append({
            "what": what,
            "status": reply.status if reply else None,
            "message": reply.message if reply else None,
            "rejected": counted.inputs_rejected if counted else None,
            "level": counted.level if counted else None,
            "window": counted.window if counted else None,
        })

sent, replies, latencies = [], [], []
missed = duplicated = resent = 0
for w in range(start, start + a.windows):
    if a.die_after and w - start == a.die_after:
        os.kill(os.getpid(), signal.SIGKILL)
    m = request(w)
    b = m.bodies[0]
    sent.append({"window": w, "seq": m.seq, "pose": [bits(b.pose.position.x), bits(b.pose.position.y), bits(b.pose.position.z)],
                 "vel": [bits(b.twist.linear.x), bits(b.twist.linear.y), bits(b.twist.linear.z)]})
    t0 = time.perf_counter()
    req_w.write(m)
    got = None
    last_send = t0
    while got is None:
        for r in rep_r.take(N=10):
            if not isinstance(r, CouplingStep):
                continue
            if r.window == w and got is None:
                if r.status != 0:
                    emit({"error": f"window {w} refused: {r.message}"})
                    raise SystemExit(1)
                got = r
            elif r.window < w:
                duplicated += 1  # a late answer to a resent request
            else:
                missed += 1
        if got is None:
            now = time.perf_counter()
            if now - last_send > 0.5:
                req_w.write(m)
                resent += 1
                last_send = now
            if now - t0 > 10:
                emit({"error": f"no reply for window {w}"})
                raise SystemExit(1)
    latencies.append(time.perf_counter() - t0)
    # what was accepted so far survives this peer's death
    print("SENT " + json.dumps(sent[-1]), flush=True)
    rb = got.bodies[0]
    replies.append({
        "window": got.window, "seq": got.seq, "contacts": rb.contacts,
        "force": [bits(rb.wrench.force.x), bits(rb.wrench.force.y), bits(rb.wrench.force.z)],
        "torque": [bits(rb.wrench.torque.x), bits(rb.wrench.torque.y), bits(rb.wrench.torque.z)],
        "pose": [bits(rb.pose.position.x), bits(rb.pose.position.y), bits(rb.pose.position.z)],
    })

lat = sorted(latencies)
emit({
    "start": start, "sent": sent, "replies": replies, "missed": missed,
    "late_duplicates": duplicated, "resent": resent, "rejections": rejections,
    "latency_p50_us": 1e6 * lat[len(lat) // 2] if lat else None,
    "latency_p99_us": 1e6 * lat[min(len(lat) - 1, int(0.99 * len(lat)))] if lat else None,
})
