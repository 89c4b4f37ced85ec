# A parallel-jaw grasp synthesized on a point cloud.
#
# pose: the gripper's TCP frame at the grasp, in the world frame: origin midway
# between the two contacts, z the approach direction (palm towards fingertips),
# y the closing axis (from contact_a towards contact_b), x = y cross z.
geometry_msgs/PoseStamped pose

# The two contact points (world frame, metres) and the surface normals there
# (unit vectors, pointing out of the object).
geometry_msgs/Point contact_a
geometry_msgs/Point contact_b
geometry_msgs/Vector3 normal_a
geometry_msgs/Vector3 normal_b

# Unit approach direction (world frame); equals the pose's z axis.
geometry_msgs/Vector3 approach

# Distance between the contacts, metres.
float64 width

# Force-moment balance quality in degrees: 180 - (A + B), A and B the angles
# between the contact line and each contact normal. 180 is a perfect antipodal
# pair, 0 the worst.
float64 quality
