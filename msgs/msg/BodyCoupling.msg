# One coupled body's side of a coupling window.
# In a request (master -> Demeter) pose and twist command a driven body for the next window
# (a kinematic body takes only the twist); wrench and contacts are ignored.
# In a reply (Demeter -> master) they are the body's state at the end of the window and the
# mean wrench the particles applied over it.

string body                   # body name, as in the scene's [[bodies]]
geometry_msgs/Pose pose       # pose of the body frame origin, world frame [m]
geometry_msgs/Twist twist     # velocity of the body frame origin [m/s] and angular velocity [rad/s]
geometry_msgs/Wrench wrench   # mean particle force [N] and torque about the centre of mass [N m]
uint32 contacts               # particle contacts on the body at the end of the window
