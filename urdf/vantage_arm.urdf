<?xml version="1.0"?>
<!--
  Vantage arm: a UR5e (published UR5e DH parameters, the same joint-origin layout as
  ur_description) on a table, with a Franka-Hand-like parallel gripper and a
  RealSense-D435-like depth camera on the flange.

  UR5e DH: d1 = 0.1625, a2 = -0.425, a3 = -0.3922, d4 = 0.1333, d5 = 0.0997, d6 = 0.0996,
  alpha = (pi/2, 0, 0, pi/2, -pi/2, 0). Joint limits: +-2 pi, elbow +-pi.

  Frames: world (table-top centre, z up) -> table, world -> base_link (on the table
  at x = -0.45) -> base_link_inertia (rotated pi about z, as in ur_description) ->
  shoulder_link -> upper_arm_link -> forearm_link -> wrist_1_link -> wrist_2_link ->
  wrist_3_link -> tool0 (flange, z out of the flange) -> gripper_hand (z approach,
  y closing axis) -> gripper_finger_left/right_link, gripper_tcp; tool0 -> camera_link
  (REP 103 body frame: x forward, along the approach) -> camera_depth_optical_frame
  (z forward, x right, y down).

  Gripper: Franka Hand dimensions: hand body 0.063 (x) x 0.205 (y, closing axis)
  x 0.0584 (z, flange to finger base, as in franka_description); fingers
  0.021 x 0.026 x 0.054, each travelling 0..0.04 m (0.08 m opening); TCP 0.1034 m
  from the flange (franka_description's hand_tcp), i.e. at the finger pads' centre.
-->
<robot name="vantage_arm">
  <material name="table_wood"><color rgba="0.65 0.5 0.35 1"/></material>
  <material name="ur_grey"><color rgba="0.7 0.7 0.7 1"/></material>
  <material name="ur_blue"><color rgba="0.2 0.4 0.7 1"/></material>
  <material name="hand_white"><color rgba="0.95 0.95 0.95 1"/></material>
  <material name="finger_black"><color rgba="0.15 0.15 0.15 1"/></material>
  <material name="camera_grey"><color rgba="0.3 0.3 0.32 1"/></material>

  <link name="world"/>

  <link name="table">
    <visual>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><box size="1.2 0.8 0.04"/></geometry>
      <material name="table_wood"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><box size="1.2 0.8 0.04"/></geometry>
    </collision>
  </link>
  <joint name="world_table_joint" type="fixed">
    <parent link="world"/>
    <child link="table"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <!-- The arm base sits on the table 0.45 m behind the table centre. -->
  <link name="base_link"/>
  <joint name="world_base_joint" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
    <origin xyz="-0.45 0 0" rpy="0 0 0"/>
  </joint>

  <link name="base_link_inertia">
    <visual>
      <origin xyz="0 0 0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.09"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.09"/></geometry>
    </collision>
  </link>
  <joint name="base_link-base_link_inertia" type="fixed">
    <parent link="base_link"/>
    <child link="base_link_inertia"/>
    <origin xyz="0 0 0" rpy="0 0 3.141592653589793"/>
  </joint>

  <link name="shoulder_link">
    <visual>
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.13"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.13"/></geometry>
    </collision>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link_inertia"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.1625" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.14"/>
  </joint>

  <link name="upper_arm_link">
    <visual>
      <origin xyz="0 0 0.069" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.138"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <visual>
      <origin xyz="-0.2125 0 0.138" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.054" length="0.425"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision>
      <origin xyz="-0.2125 0 0.138" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.054" length="0.425"/></geometry>
    </collision>
  </link>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.14"/>
  </joint>

  <link name="forearm_link">
    <visual>
      <origin xyz="0 0 0.07" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.13"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <visual>
      <origin xyz="-0.1961 0 0.007" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.3922"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision>
      <origin xyz="-0.1961 0 0.007" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.3922"/></geometry>
    </collision>
  </link>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="-0.425 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="150" velocity="3.14"/>
  </joint>

  <link name="wrist_1_link">
    <visual>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.11"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.11"/></geometry>
    </collision>
  </link>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="-0.3922 0 0.1333" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="6.28"/>
  </joint>

  <link name="wrist_2_link">
    <visual>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.11"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.11"/></geometry>
    </collision>
  </link>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 -0.0997 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="6.28"/>
  </joint>

  <link name="wrist_3_link">
    <visual>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.04"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.04"/></geometry>
    </collision>
  </link>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0.0996 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="6.28"/>
  </joint>

  <link name="tool0"/>
  <joint name="wrist_3-tool0" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <link name="gripper_hand">
    <visual>
      <origin xyz="0 0 0.0292" rpy="0 0 0"/>
      <geometry><box size="0.063 0.205 0.0584"/></geometry>
      <material name="hand_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0292" rpy="0 0 0"/>
      <geometry><box size="0.063 0.205 0.0584"/></geometry>
    </collision>
  </link>
  <joint name="tool0-gripper_hand" type="fixed">
    <parent link="tool0"/>
    <child link="gripper_hand"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <!-- Finger frames sit at the finger base on the closing axis; each finger moves
       outwards (+y left, -y right) by its joint value, 0 = closed. -->
  <link name="gripper_finger_left">
    <visual>
      <origin xyz="0 0.013 0.027" rpy="0 0 0"/>
      <geometry><box size="0.021 0.026 0.054"/></geometry>
      <material name="finger_black"/>
    </visual>
    <collision>
      <origin xyz="0 0.013 0.027" rpy="0 0 0"/>
      <geometry><box size="0.021 0.026 0.054"/></geometry>
    </collision>
  </link>
  <joint name="gripper_finger_left_joint" type="prismatic">
    <parent link="gripper_hand"/>
    <child link="gripper_finger_left"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="100" velocity="0.2"/>
  </joint>

  <link name="gripper_finger_right">
    <visual>
      <origin xyz="0 -0.013 0.027" rpy="0 0 0"/>
      <geometry><box size="0.021 0.026 0.054"/></geometry>
      <material name="finger_black"/>
    </visual>
    <collision>
      <origin xyz="0 -0.013 0.027" rpy="0 0 0"/>
      <geometry><box size="0.021 0.026 0.054"/></geometry>
    </collision>
  </link>
  <joint name="gripper_finger_right_joint" type="prismatic">
    <parent link="gripper_hand"/>
    <child link="gripper_finger_right"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" effort="100" velocity="0.2"/>
  </joint>

  <link name="gripper_tcp"/>
  <joint name="gripper_hand-tcp" type="fixed">
    <parent link="gripper_hand"/>
    <child link="gripper_tcp"/>
    <origin xyz="0 0 0.1034" rpy="0 0 0"/>
  </joint>

  <!-- Camera beside the hand (on its +x side), looking along the approach axis.
       camera_link is the REP 103 body frame of the sensor (x forward, y left, z up). -->
  <link name="camera_link">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.025 0.09 0.025"/></geometry>
      <material name="camera_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.025 0.09 0.025"/></geometry>
    </collision>
  </link>
  <joint name="tool0-camera_link" type="fixed">
    <parent link="tool0"/>
    <child link="camera_link"/>
    <origin xyz="0.055 0 0.0125" rpy="0 -1.5707963267948966 0"/>
  </joint>

  <link name="camera_depth_optical_frame"/>
  <joint name="camera_link-optical" type="fixed">
    <parent link="camera_link"/>
    <child link="camera_depth_optical_frame"/>
    <origin xyz="0.0125 0 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>
</robot>
