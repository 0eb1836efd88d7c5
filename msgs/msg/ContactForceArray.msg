# All particle contacts on the coupled bodies after one coupling window.
# The forces of the contacts of body k sum to the force of that body's WrenchStamped of the
# same window (same header stamp and seq).

std_msgs/Header header        # stamp: simulation time [s]; frame_id: the world frame
uint64 seq                    # +1 per message on this topic; a gap means lost messages
uint64 window                 # coupling windows completed
string[] bodies               # coupled body names, in scene order
ContactForce[] contacts
