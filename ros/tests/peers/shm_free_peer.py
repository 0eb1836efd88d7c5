"""Free mode over iceoryx2: subscribes to the node's window results, sends one command
packet (lift the plate 0.01 mm) and checks that the results show it, and that their sequence
numbers account for every window (received or found missing)."""

import argparse
import time

import iceoryx2 as iox2

from demeter_types import emit
from shm_packets import node as shm_node, SUBSCRIBER_BUFFER, CouplingPacket, name

ap = argparse.ArgumentParser()
ap.add_argument("--prefix", required=True)
ap.add_argument("--windows", type=int, required=True)
ap.add_argument("--timeout", type=float, default=60.0)
a = ap.parse_args()

node = shm_node(a.prefix)
deadline = time.time() + a.timeout


def open_service(svc):
    # this peer starts first: it creates the services the node then opens
    return (node.service_builder(iox2.ServiceName.new(svc)).publish_subscribe(CouplingPacket)
            .subscriber_max_buffer_size(SUBSCRIBER_BUFFER).open_or_create())


results = open_service("demeter/results").subscriber_builder().buffer_size(SUBSCRIBER_BUFFER).create()
commands = open_service("demeter/commands").publisher_builder().create()
seen = {}
sent_at = None
last_new = time.time()
while time.time() < deadline:
    while True:
        s = results.receive()
        if s is None:
            break
        p = CouplingPacket.from_buffer_copy(s.payload().contents)
        seen[p.seq] = (p.window, p.bodies[0].pose[2])
        last_new = time.time()
    if sent_at is None and len(seen) >= 5:
        c = CouplingPacket(seq=0, window=0, n_bodies=1, sim_time=0.0)
        c.bodies[0].name = name("plate")
        for i, v in enumerate((0.025, 0.025, -0.00499, 0.0, 0.0, 0.0, 1.0)):
            c.bodies[0].pose[i] = v
        commands.send_copy(c)
        sent_at = max(seen)
    if seen and max(seen) >= a.windows - 1:
        break
    if seen and time.time() - last_new > 2.0:
        break  # the node is done; the tail it did not deliver counts as missing
    time.sleep(0.0005)

ordered = sorted(seen)
after = [z for q, (w, z) in seen.items() if sent_at is not None and q > sent_at + 2]
emit({
    "received": len(seen), "last_seq": ordered[-1] if ordered else None,
    "first_seq": ordered[0] if ordered else None,
    # windows between the first and the last packet seen that never arrived
    "missing": (ordered[-1] - ordered[0] + 1 - len(seen)) if ordered else None,
    "z_before": seen[ordered[0]][1] if ordered else None,
    "z_after": sorted(set(after)),
})
