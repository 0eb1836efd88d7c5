# One lockstep coupling exchange. A master sends a request for window n (the number of
# windows completed so far); Demeter applies its commands, advances one window and replies
# with the same window number and the bodies' wrenches. A repeated request for the window
# just stepped gets the stored reply again; the step is never taken twice. A request Demeter
# refuses (another window, a malformed command) gets a reply with status REJECTED and the
# reason, and changes nothing.

uint8 OK = 0
uint8 REJECTED = 1
uint8 FAILED = 2

std_msgs/Header header        # request: simulation time at the start of the window; reply: at its end [s]
uint64 seq                    # +1 per message from this sender; a gap means lost messages
uint64 window                 # index of the window this message belongs to
uint8 status                  # replies: OK, REJECTED (nothing changed) or FAILED (the simulation stopped)
string message                # replies: why a request was rejected or the simulation stopped
BodyCoupling[] bodies
BeltSpeed[] belts             # requests only: belt speeds from this window on
