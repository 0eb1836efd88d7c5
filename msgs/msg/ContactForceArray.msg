# All particle contacts on the coupled bodies after one coupling window (the forces of the
# window's last force evaluation). The forces of the contacts of body k sum to the force of
# that body's WrenchStamped of the same window (same header stamp).

std_msgs/Header header        # stamp: simulation time [s]; frame_id: the world frame
uint64 seq                    # +1 per message on this topic; a gap means lost messages
uint64 window                 # coupling windows completed
string[] bodies               # coupled body names, in scene order
ContactForce[] contacts
