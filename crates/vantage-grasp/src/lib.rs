//! Grasp synthesis: antipodal pair scoring and parallel-gripper collision checks.
