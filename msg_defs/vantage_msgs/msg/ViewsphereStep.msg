# Move the camera one step on the viewsphere around the object.
#
# direction is defined in the camera image: N is image-up (-y of the optical
# frame), E image-right (+x). The target viewpoint after the step is given too,
# so that the executor (the simulator, or a real arm's motion node) needs no
# state of its own to follow the policy.

uint8 N=0
uint8 NW=1
uint8 W=2
uint8 SW=3
uint8 S=4
uint8 SE=5
uint8 E=6
uint8 NE=7

# frame_id: the frame of centre (world).
std_msgs/Header header

# The direction taken (after any workspace replacement).
uint8 direction

# Step size on the sphere, degrees (default 20).
float64 step_deg

# The viewsphere: centre and radius (metres).
geometry_msgs/Point centre
float64 radius

# The target viewpoint: azimuth about the world z axis and polar angle from the
# vertical, radians.
float64 azimuth
float64 polar

# 1 for the first step of an episode, 2 for the second, ...
uint32 step_index
