# One contact between a particle and a coupled body at the end of a coupling window.
# World frame, SI units (REP 103).

uint64 particle_id            # stable particle id (the same over the whole run)
uint32 body                   # index into ContactForceArray.bodies
geometry_msgs/Point point     # contact point on the body's surface [m]
geometry_msgs/Vector3 force   # force the particle exerts on the body [N]
float64 overlap               # normal overlap [m] (negative: a liquid bridge across a gap)
