#!/usr/bin/env python3
"""Dig cycle over ROS 2: a lockstep master (rclpy) that drives the excavator bucket of
scenes/excavator_bucket.toml through its dig cycle (penetrate, drag, curl, lift), records the
soil's wrench on the bucket window by window, and plots force against time into a PNG.

This is the example to copy when a robot or machine simulator owns the bucket: replace
`table_command` with your controller's pose and twist, keep the loop.

Run (with the ROS 2 Python environment of scripts/ros2-env.sh, inside a network namespace
as the tests do, or on a machine whose DDS traffic may leave it):

    demeter-ros scenes/excavator_bucket.toml --mode lockstep --windows 3571 &
    python ros/examples/dig_cycle.py --scene scenes/excavator_bucket.toml --png dig.png

What travels (demeter_msgs, see msgs/msg/): for window n the master publishes a
CouplingStep on /demeter/step_request with the bucket's pose at t = n H (H = substeps · dt,
the coupling window) and the twist that takes it to the pose of t + H; the node steps one
window and answers on /demeter/step_reply with the window's mean wrench of the particles on
every body [N, N·m about the centre of mass]. A request left unanswered for 0.5 s is sent
again (the node answers a repeat with the stored reply and never steps twice).

The commands are computed exactly as the engine follows the scene's motion table when no
master commands the bucket (`BodyProgram::command` in src/coupling/machine.rs): the same
interpolation, the same quaternion (cos θ/2, axis sin θ/2), which the node normalises on
arrival. So this master's run is bit for bit the run of the table itself
(ros/tests/topics.rs checks it); `--follow-table` sends no pose and lets the node's table
drive, for that comparison. The table is read from the scene (inline `motion = {...}`);
the scene must give `dt` (not "auto"), because the master needs H to the last bit.

Output: `RESULT {json}` on stdout (the windows, and each reply's wrench as IEEE-754 bits so
that a test can compare it exactly), `--csv` a table t, Fx, Fy, Fz, Tx, Ty, Tz, and `--png`
the plot (matplotlib, Agg backend: no display needed).
"""

import argparse
import bisect
import json
import math
import os
import struct
import sys
import time
import tomllib
from collections import deque

ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
ap.add_argument("--scene", required=True, help="the scene the node runs (for the table and H)")
ap.add_argument("--body", default="bucket", help="the driven body to command")
ap.add_argument("--windows", type=int, help="windows to run (default: the scene's duration)")
ap.add_argument("--follow-table", action="store_true",
                help="send no pose: the node follows the scene's motion table itself")
ap.add_argument("--csv", help="write t [s], force [N] and torque [N m] per window here")
ap.add_argument("--png", help="write the force-against-time plot here")
ap.add_argument("--timeout", type=float, default=60.0, help="seconds to wait for the node")
a = ap.parse_args()


def bits(x):
    """The IEEE-754 bits of a float, so that JSON carries it exactly."""
    return struct.unpack("<Q", struct.pack("<d", float(x)))[0]


def emit(obj):
    print("RESULT " + json.dumps(obj), flush=True)


# --- the scene: the window length H and the body's motion table -------------------------
with open(a.scene, "rb") as f:
    scene = tomllib.load(f)
sim = scene.get("simulation", {})
dt = sim.get("dt")
if not isinstance(dt, (int, float)):
    sys.exit(f"{a.scene}: simulation.dt must be a number (is {dt!r}); the master needs H exactly")
dt = float(dt)
factor = float(scene.get("coarse_graining", {}).get("factor", 1.0))
if factor != 1.0:
    dt *= factor  # a fixed dt scales with the coarse-graining factor (src/scene/coarse.rs)
substeps = int(scene.get("coupling", {}).get("substeps", 10))
H = substeps * dt
body = next((b for b in scene.get("bodies", []) if b["name"] == a.body), None)
if body is None or "motion" not in body or "times" not in body["motion"]:
    sys.exit(f"{a.scene}: no body \"{a.body}\" with an inline motion table")
if any(float(x) != 0.0 for x in body.get("rotation", [0.0, 0.0, 0.0])):
    sys.exit("this example composes no initial rotation: give the body none (rotation = 0)")
m = body["motion"]
times = [float(t) for t in m["times"]]
if len(times) < 1 or any(b <= a for a, b in zip(times, times[1:])):
    sys.exit(f"{a.scene}: the motion table's times must increase strictly")
disp = [[float(x) for x in d] for d in m.get("displacement", [[0.0] * 3] * len(times))]
angle = [math.radians(float(x)) for x in m.get("angle", [0.0] * len(times))]
ax = [float(x) for x in m.get("axis", [0.0, 0.0, 1.0])]
norm = math.sqrt(ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2])
if norm != 1.0:
    ax = [x / norm for x in ax]
if len(body.get("position", [])) != 3:
    sys.exit(f"{a.scene}: body \"{a.body}\" needs position = [x, y, z]")
origin = [float(x) for x in body["position"]]
windows = a.windows if a.windows is not None else round(float(sim["duration"]) / H)


interpolation = m.get("interpolation", "linear")
if interpolation not in ("linear", "monotone_cubic"):
    sys.exit(f"{a.scene}: unknown interpolation {interpolation!r}")


def monotone_slope(y, k):
    """The slope at row k of the monotone cubic through (times, y): zero at the ends and
    where the secants on either side differ in sign, else their weighted harmonic mean
    (Fritsch & Butland 1984), as the engine computes it."""
    if k == 0 or k + 1 >= len(times):
        return 0.0
    h0, h1 = times[k] - times[k - 1], times[k + 1] - times[k]
    d0, d1 = (y[k] - y[k - 1]) / h0, (y[k + 1] - y[k]) / h1
    if d0 * d1 <= 0.0:
        return 0.0
    w1, w2 = 2.0 * h1 + h0, h1 + 2.0 * h0
    return (w1 + w2) / (w1 / d0 + w2 / d1)


def hermite(y0, y1, m0, m1, h, s):
    s2, s3 = s * s, s * s * s
    h00 = 2.0 * s3 - 3.0 * s2 + 1.0
    h10 = s3 - 2.0 * s2 + s
    h01 = -2.0 * s3 + 3.0 * s2
    h11 = s3 - s2
    return h00 * y0 + h10 * h * m0 + h01 * y1 + h11 * h * m1


def table_at(t):
    """Displacement [m] and angle [rad] of the table at t [s] (held before the first row and
    after the last), interpolated as the scene says: the same operations in the same order
    as `BodyProgram::at`, so the same bits."""
    n = len(times)
    if t <= times[0]:
        return disp[0], angle[0]
    if t >= times[-1]:
        return disp[-1], angle[-1]
    k = min(max(bisect.bisect_right(times, t), 1), n - 1)
    h = times[k] - times[k - 1]
    s = (t - times[k - 1]) / h
    if interpolation == "linear":
        d = [disp[k - 1][i] + (disp[k][i] - disp[k - 1][i]) * s for i in range(3)]
        return d, angle[k - 1] + (angle[k] - angle[k - 1]) * s

    def cubic(y):
        return hermite(y[k - 1], y[k], monotone_slope(y, k - 1), monotone_slope(y, k), h, s)

    d = [cubic([row[i] for row in disp]) for i in range(3)]
    return d, cubic(angle)


def table_command(window):
    """The bucket's command for `window`: pose at t = n H (position [m], quaternion x, y, z,
    w) and the twist [m/s, rad/s] that reaches the pose of t + H."""
    t = window * H
    d0, a0 = table_at(t)
    d1, a1 = table_at(t + H)
    pos = [origin[i] + d0[i] for i in range(3)]
    s, c = math.sin(a0 / 2.0), math.cos(a0 / 2.0)
    quat = (ax[0] * s, ax[1] * s, ax[2] * s, c)
    lin = [(d1[i] - d0[i]) / H for i in range(3)]
    w = (a1 - a0) / H
    return pos, quat, lin, [ax[0] * w, ax[1] * w, ax[2] * w]


# --- ROS 2 --------------------------------------------------------------------------------
import rclpy  # noqa: E402  (after the scene checks: a bad scene needs no ROS)
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from demeter_msgs.msg import BodyCoupling, CouplingStep, SimStatus  # noqa: E402


def reliable(depth=100, transient=False):
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if transient
                      else DurabilityPolicy.VOLATILE)


rclpy.init()
node = rclpy.create_node("demeter_dig_cycle")
requests = node.create_publisher(CouplingStep, "/demeter/step_request", reliable())
inbox, statuses = deque(), deque()
node.create_subscription(CouplingStep, "/demeter/step_reply", lambda m: inbox.append(m), reliable())
node.create_subscription(SimStatus, "/demeter/status", lambda m: statuses.append(m),
                         reliable(10, True))

# the node's transient-local status says it is up and which window is next
deadline = time.time() + a.timeout
start = None
while start is None and time.time() < deadline:
    rclpy.spin_once(node, timeout_sec=0.01)
    while statuses:
        start = statuses.popleft().window
if start is None:
    emit({"error": "no status from the node"})
    raise SystemExit(1)
while requests.get_subscription_count() == 0 and time.time() < deadline:
    rclpy.spin_once(node, timeout_sec=0.01)
settle = time.time() + 0.2
while time.time() < settle:
    rclpy.spin_once(node, timeout_sec=0.01)


def request(window, seq):
    r = CouplingStep()
    ns = round(window * H * 1e9)
    r.header.stamp.sec, r.header.stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
    r.header.frame_id = "world"
    r.seq, r.window = seq, window
    if not a.follow_table:
        pos, quat, lin, ang = table_command(window)
        b = BodyCoupling()
        b.body = a.body
        b.pose.position.x, b.pose.position.y, b.pose.position.z = pos
        (b.pose.orientation.x, b.pose.orientation.y,
         b.pose.orientation.z, b.pose.orientation.w) = quat
        b.twist.linear.x, b.twist.linear.y, b.twist.linear.z = lin
        b.twist.angular.x, b.twist.angular.y, b.twist.angular.z = ang
        r.bodies = [b]
    return r


rows, wrench_bits, resent = [], [], 0
t_start = time.perf_counter()
for k, w in enumerate(range(start, start + windows)):
    msg = request(w, k)
    requests.publish(msg)
    sent_at = t0 = time.perf_counter()
    got = None
    while got is None:
        rclpy.spin_once(node, timeout_sec=0.05)
        while inbox:
            r = inbox.popleft()
            if r.window == w and got is None:
                if r.status != CouplingStep.OK:
                    emit({"error": f"window {w} refused: {r.message}"})
                    raise SystemExit(1)
                got = r
        now = time.perf_counter()
        if got is None and now - sent_at > 0.5:
            requests.publish(msg)
            resent += 1
            sent_at = now
        if got is None and now - t0 > 30:
            emit({"error": f"no reply for window {w}"})
            raise SystemExit(1)
    mine = next((b for b in got.bodies if b.body == a.body), None)
    if mine is None:
        emit({"error": f"the reply has no body \"{a.body}\""})
        raise SystemExit(1)
    f, q = mine.wrench.force, mine.wrench.torque
    rows.append(((w + 1) * H, f.x, f.y, f.z, q.x, q.y, q.z))
    wrench_bits.append([bits(v) for v in rows[-1][1:]])
wall = time.perf_counter() - t_start

if a.csv:
    with open(a.csv, "w") as out:
        out.write("time_s,Fx_N,Fy_N,Fz_N,Tx_Nm,Ty_Nm,Tz_Nm\n")
        for r in rows:
            out.write(",".join(repr(v) for v in r) + "\n")
if a.png:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = [r[0] for r in rows]
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    for i, name in enumerate(["Fx", "Fy", "Fz"]):
        top.plot(t, [r[1 + i] for r in rows], label=name, linewidth=0.8)
    for i, name in enumerate(["Tx", "Ty", "Tz"]):
        bottom.plot(t, [r[4 + i] for r in rows], label=name, linewidth=0.8)
    for row in times[1:-1]:
        for axes in (top, bottom):
            axes.axvline(row, color="0.8", linewidth=0.5, zorder=0)
    top.set_ylabel("force of the soil on the bucket [N]")
    bottom.set_ylabel("torque about its centre of mass [N m]")
    bottom.set_xlabel("time [s] (grey: rows of the motion table)")
    top.set_title(f"{os.path.basename(a.scene)}: dig cycle over ROS 2 lockstep, "
                  f"{windows} windows of {H * 1e3:.3g} ms")
    top.legend(loc="upper left")
    bottom.legend(loc="upper left")
    fig.tight_layout()
    fig.savefig(a.png, dpi=100)

peak = max((math.sqrt(r[1] ** 2 + r[2] ** 2 + r[3] ** 2) for r in rows), default=0.0)
emit({"start": start, "windows": len(rows), "window_s": H, "resent": resent,
      "wall_s": wall, "real_time_factor": len(rows) * H / wall if wall > 0 else None,
      "peak_force_N": peak, "wrench": wrench_bits})
node.destroy_node()
rclpy.shutdown()
