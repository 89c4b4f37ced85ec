//! ROS 2 glue: ros2-client nodes, --ros-args, parameters and the transport trait.
