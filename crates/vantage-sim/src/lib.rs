//! Simulation: URDF arm kinematics, viewsphere, objects, scenes and depth rendering.
