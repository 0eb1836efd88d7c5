# Speed of a belt surface (a body's or a wall's collider with a surface_velocity).

string name                   # body or wall name
float64 speed                 # along the belt's direction in the scene [m/s]
