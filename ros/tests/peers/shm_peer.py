"""Drives the plate in lockstep over iceoryx2 shared memory (the PyPI iceoryx2 package):
one request packet per window on the request-response service, one response back. Reports
commands and replies bit-exactly and the round-trip latencies, like lockstep_peer.py.
--bad first sends malformed requests (NaN pose, unknown body, wrong window) and checks
that each comes back REJECTED with a message."""

import argparse
import ctypes
import math
import time

import iceoryx2 as iox2

from demeter_types import bits, emit
from shm_packets import node as shm_node, CouplingPacket, name, text
from motion import command


ap = argparse.ArgumentParser()
ap.add_argument("--windows", type=int, required=True)
ap.add_argument("--h", type=float, default=2e-4)
ap.add_argument("--prefix", required=True)
ap.add_argument("--bad", action="store_true")
ap.add_argument("--timeout", type=float, default=60.0)
a = ap.parse_args()

node = shm_node(a.prefix)
deadline = time.time() + a.timeout
service = None
while service is None:
    try:
        service = (
            node.service_builder(iox2.ServiceName.new("demeter/coupling"))
            .request_response(CouplingPacket, CouplingPacket)
            .open()
        )
    except Exception:
        if time.time() > deadline:
            emit({"error": "the node's coupling service did not appear"})
            raise SystemExit(1)
        time.sleep(0.02)
client = service.client_builder().create()
seq = 0


def request(window, body="plate", pose=None):
    global seq
    (x, y, z), (vx, vy, vz) = command(window, a.h)
    if pose is not None:
        x, y, z = pose
    p = CouplingPacket(seq=seq, window=window, sim_time=window * a.h, n_bodies=1)
    p.bodies[0].name = name(body)
    for i, v in enumerate((x, y, z, 0.0, 0.0, 0.0, 1.0)):
        p.bodies[0].pose[i] = v
    for i, v in enumerate((vx, vy, vz, 0.0, 0.0, 0.0)):
        p.bodies[0].twist[i] = v
    seq += 1
    return p


def exchange(p):
    pending = client.send_copy(p)
    while True:
        r = pending.receive()
        if r is not None:
            return CouplingPacket.from_buffer_copy(r.payload().contents)
        if time.time() > deadline:
            emit({"error": f"no response for window {p.window}"})
            raise SystemExit(1)


rejections = []
if a.bad:
    for what, p in [
        ("nan pose", request(0, pose=(math.nan, 0.025, -0.005))),
        ("unknown body", request(0, body="no_such_body")),
        ("wrong window", request(5)),
    ]:
        r = exchange(p)
        rejections.append({"what": what, "status": r.status, "message": text(r.message)})

sent, replies, latencies = [], [], []
missed = 0
for w in range(a.windows):
    p = request(w)
    b = p.bodies[0]
    sent.append({"window": w, "seq": p.seq, "pose": [bits(b.pose[0]), bits(b.pose[1]), bits(b.pose[2])],
                 "vel": [bits(b.twist[0]), bits(b.twist[1]), bits(b.twist[2])]})
    t0 = time.perf_counter()
    r = exchange(p)
    latencies.append(time.perf_counter() - t0)
    if r.status != 0 or r.window != w:
        missed += 1
    rb = r.bodies[0]
    replies.append({
        "window": r.window, "seq": r.seq, "contacts": rb.contacts, "status": r.status,
        "force": [bits(rb.wrench[0]), bits(rb.wrench[1]), bits(rb.wrench[2])],
        "torque": [bits(rb.wrench[3]), bits(rb.wrench[4]), bits(rb.wrench[5])],
        "pose": [bits(rb.pose[0]), bits(rb.pose[1]), bits(rb.pose[2])],
    })

lat = sorted(latencies)
emit({
    "start": 0, "sent": sent, "replies": replies, "missed": missed, "rejections": rejections,
    "latency_p50_us": 1e6 * lat[len(lat) // 2],
    "latency_p99_us": 1e6 * lat[min(len(lat) - 1, int(0.99 * len(lat)))],
})
