# Node status: published after every window (free mode: at most every status period) and on
# every rejected input.

uint8 OK = 0
uint8 WARN = 1
uint8 ERROR = 2
uint8 FREE = 0
uint8 LOCKSTEP = 1

std_msgs/Header header        # stamp: simulation time [s]
uint64 seq                    # +1 per status message
uint64 window                 # coupling windows completed
uint8 mode                    # FREE or LOCKSTEP
uint32 particles
uint32 contacts               # particle-particle contacts
float64 kinetic_energy        # [J]
float64 real_time_factor      # simulated seconds per wall-clock second
uint64 inputs_received        # commands and step requests accepted
uint64 inputs_lost            # sequence numbers skipped by the senders
uint64 inputs_duplicated      # repeated or older sequence numbers (ignored)
uint64 inputs_stale           # inputs older than the staleness limit (ignored)
uint64 inputs_rejected        # malformed or out-of-range inputs (ignored)
uint8 level                   # OK, WARN or ERROR (of the message below)
string message                # what happened last, empty when nothing to report
