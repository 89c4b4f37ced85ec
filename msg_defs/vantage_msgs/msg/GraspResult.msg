# The outcome of one viewpoint-optimization episode.

std_msgs/Header header

# True when a grasp of quality at or above the threshold was found within the
# step limit.
bool success

# Empty on success; otherwise why the episode ended without a good grasp.
string reason

# The best grasp of the last synthesis (all zeros if none was found).
Grasp grasp

# Viewsphere steps taken before the grasp was found (0 = the first view).
uint32 steps

# The policy that chose the steps: "random", "heuristic", "learned", ...
string policy

# The object name and the scene seed of the episode.
string object
uint64 seed

# The direction of each step taken (ViewsphereStep constants), in order.
uint8[] directions

# The best grasp quality after each view (steps + 1 entries), degrees.
float64[] qualities
