"""Counts the contact arrays that arrive during a burst and finds the lost ones by their
sequence numbers (gaps, and a missing tail against the node's final window count)."""

import argparse
import time

from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from demeter_types import ContactForceArray, SimStatus, emit, participant, qos_keep_all, qos_reliable

ap = argparse.ArgumentParser()
ap.add_argument("--expected", type=int, required=True)
ap.add_argument("--timeout", type=float, default=120.0)
ap.add_argument("--lossy", action="store_true",
                help="a best-effort reader that keeps only the latest array and reads slowly: "
                     "it loses arrays on purpose, to show that the loss is found")
a = ap.parse_args()

dp = participant()
if a.lossy:
    from cyclonedds.core import Policy, Qos
    rq = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1))
else:
    rq = qos_keep_all()
contacts = DataReader(dp, Topic(dp, "rt/demeter/contact_forces", ContactForceArray), qos=rq)
status = DataReader(dp, Topic(dp, "rt/demeter/status", SimStatus), qos=qos_reliable(10, transient=True))
print("peer ready", flush=True)

seqs, sizes = set(), []
first = last = None
final_window = 0
deadline = time.time() + a.timeout
quiet_since = None
while time.time() < deadline:
    got = False
    for m in contacts.take(N=256):
        if isinstance(m, ContactForceArray):
            now = time.perf_counter()
            first = now if first is None else first
            last = now
            seqs.add(m.seq)
            sizes.append(len(m.contacts))
            got = True
    for s in status.take(N=100):
        if isinstance(s, SimStatus):
            final_window = max(final_window, s.window)
    if final_window >= a.expected:
        if got:
            quiet_since = None
        elif quiet_since is None:
            quiet_since = time.time()
        elif time.time() - quiet_since > 1.0:
            break
    if not got:
        time.sleep(0.001)
    elif a.lossy:
        time.sleep(0.02)

expected = set(range(final_window))
gaps = 0
ordered = sorted(seqs)
for x, y in zip(ordered, ordered[1:]):
    gaps += y - x - 1
tail = final_window - 1 - ordered[-1] if ordered else final_window
span = (last - first) if first is not None and last is not None else 0.0
emit({
    "published": final_window, "received": len(seqs), "lost": len(expected - seqs),
    "lost_at_start": ordered[0] if ordered else 0, "lost_in_gaps": gaps, "lost_at_end": tail, "contacts_per_array": max(sizes) if sizes else 0,
    # CDR: uint64 id, uint32 body, 4 bytes padding, point, force, overlap = 72 bytes
    "bytes_per_array": 72 * (max(sizes) if sizes else 0) + 100,
    "receive_rate_hz": (len(seqs) - 1) / span if span > 0 else None,
})
