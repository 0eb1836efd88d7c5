# One lockstep coupling exchange. A master sends a request for window n (the number of
# windows completed so far); Demeter applies its commands, advances one window and replies
# with the same window number and the bodies' wrenches. A repeated request for a window
# already stepped gets the stored reply again; the step is never taken twice.

std_msgs/Header header        # request: simulation time at the start of the window; reply: at its end [s]
uint64 seq                    # +1 per message from this sender; a gap means lost messages
uint64 window                 # index of the window this message belongs to
BodyCoupling[] bodies
BeltSpeed[] belts             # requests only: belt speeds from this window on
