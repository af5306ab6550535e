<?xml version="1.0"?>
<!--
  The Rethink Robotics Sawyer arm of the paper's Section 5.3, written for pi2kcca (no meshes).

  Source of the numbers: the manufacturer's public robot description (the sawyer_description
  package of Rethink Robotics), as tabulated in the project's kinematics notes (see
  docs/robots.md): every joint origin (xyz, rpy), the position limits and the velocity limits
  below are those published numbers. Every arm joint turns about its child frame's z axis.
  URDF rpy means R = Rz(yaw) Ry(pitch) Rx(roll).

  Frames: `base` and `right_arm_base_link` coincide; the paper's Cartesian points are in the
  `base` frame. `right_hand` is the manufacturer's default end-point frame. At q = 0 it is at
  (1.0155, 0.1603, 0.3170) m. right_j6 (the paper's q7) turns about the axis right_hand lies on,
  so it moves no position; the paper uses the other six joints.

  Dynamics (for the MuJoCo simulation, docs/simulation.md). Source: the same manufacturer's
  description (sawyer_description, urdf/sawyer_base.urdf.xacro), as tabulated in the project's
  dynamics notes: every link's mass, centre of mass and inertia (about the centre of mass, axes
  parallel to the link frame), every joint's effort limit and its damping and friction. The
  description's head (1.5795 kg on right_l0) and its pedestal are left out: the head moves with
  right_l0 alone, so it matters to right_j0 only, and its centre of mass lies 5 mm from
  right_j0's vertical axis, so gravity puts no torque on it; the pedestal does not move.
-->
<robot name="sawyer">
  <link name="base"/>
  <link name="right_arm_base_link">
    <inertial>
      <origin xyz="-0.0006241 -2.8025e-05 0.065404" rpy="0 0 0"/>
      <mass value="2.0687"/>
      <inertia ixx="0.0067599" ixy="-4.2024e-05" ixz="-6.1904e-07" iyy="0.0067877" iyz="1.5888e-05" izz="0.0074031"/>
    </inertial>
  </link>
  <link name="right_l0">
    <inertial>
      <origin xyz="0.024366 0.010969 0.14363" rpy="0 0 0"/>
      <mass value="5.3213"/>
      <inertia ixx="0.053314" ixy="0.0047093" ixz="0.011734" iyy="0.057902" iyz="0.0080179" izz="0.023659"/>
    </inertial>
  </link>
  <link name="right_l1">
    <inertial>
      <origin xyz="-0.0030849 -0.026811 0.092521" rpy="0 0 0"/>
      <mass value="4.505"/>
      <inertia ixx="0.022398" ixy="-0.00023986" ixz="-0.00029362" iyy="0.014613" iyz="-0.0060875" izz="0.017295"/>
    </inertial>
  </link>
  <link name="right_l2">
    <inertial>
      <origin xyz="-0.00016044 -0.014967 0.13582" rpy="0 0 0"/>
      <mass value="1.745"/>
      <inertia ixx="0.025506" ixy="4.4101e-06" ixz="1.4955e-05" iyy="0.0253" iyz="-0.0033204" izz="0.0034179"/>
    </inertial>
  </link>
  <link name="right_l3">
    <inertial>
      <origin xyz="-0.0048135 -0.0281 -0.084154" rpy="0 0 0"/>
      <mass value="2.5097"/>
      <inertia ixx="0.01016" ixy="-9.7452e-06" ixz="0.00026624" iyy="0.0065685" iyz="0.0030316" izz="0.0069078"/>
    </inertial>
  </link>
  <link name="right_l4">
    <inertial>
      <origin xyz="-0.0018844 0.0069001 0.1341" rpy="0 0 0"/>
      <mass value="1.1136"/>
      <inertia ixx="0.013557" ixy="1.8109e-05" ixz="0.00013523" iyy="0.013555" iyz="0.0010561" izz="0.0013658"/>
    </inertial>
  </link>
  <link name="right_l5">
    <inertial>
      <origin xyz="0.0061133 -0.023697 0.076416" rpy="0 0 0"/>
      <mass value="1.5625"/>
      <inertia ixx="0.0047328" ixy="0.00011526" ixz="4.6269e-05" iyy="0.0029676" iyz="-0.0011557" izz="0.0031762"/>
    </inertial>
  </link>
  <link name="right_l6">
    <inertial>
      <origin xyz="-8.0726e-06 0.0085838 -0.0049566" rpy="0 0 0"/>
      <mass value="0.3292"/>
      <inertia ixx="0.00031105" ixy="1.4771e-06" ixz="-3.7074e-07" iyy="0.00021549" iyz="-8.4533e-06" izz="0.00035976"/>
    </inertial>
  </link>
  <link name="right_hand"/>

  <joint name="right_arm_mount" type="fixed">
    <parent link="base"/>
    <child link="right_arm_base_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <joint name="right_j0" type="revolute">
    <parent link="right_arm_base_link"/>
    <child link="right_l0"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0503" upper="3.0503" velocity="1.74" effort="80"/>
    <dynamics damping="5.0" friction="5.0"/>
  </joint>

  <joint name="right_j1" type="revolute">
    <parent link="right_l0"/>
    <child link="right_l1"/>
    <origin xyz="0.081 0.05 0.237" rpy="-1.57079632679 1.57079632679 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.8095" upper="2.2736" velocity="1.328" effort="80"/>
    <dynamics damping="5.0" friction="5.0"/>
  </joint>

  <joint name="right_j2" type="revolute">
    <parent link="right_l1"/>
    <child link="right_l2"/>
    <origin xyz="0 -0.14 0.1425" rpy="1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0426" upper="3.0426" velocity="1.957" effort="40"/>
    <dynamics damping="5.0" friction="5.0"/>
  </joint>

  <joint name="right_j3" type="revolute">
    <parent link="right_l2"/>
    <child link="right_l3"/>
    <origin xyz="0 -0.042 0.26" rpy="-1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0439" upper="3.0439" velocity="1.957" effort="40"/>
    <dynamics damping="5.0" friction="5.0"/>
  </joint>

  <joint name="right_j4" type="revolute">
    <parent link="right_l3"/>
    <child link="right_l4"/>
    <origin xyz="0 -0.125 -0.1265" rpy="1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9761" upper="2.9761" velocity="3.485" effort="9"/>
    <dynamics damping="5.0" friction="5.0"/>
  </joint>

  <joint name="right_j5" type="revolute">
    <parent link="right_l4"/>
    <child link="right_l5"/>
    <origin xyz="0 0.031 0.275" rpy="-1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9761" upper="2.9761" velocity="3.485" effort="9"/>
    <dynamics damping="5.0" friction="5.0"/>
  </joint>

  <joint name="right_j6" type="revolute">
    <parent link="right_l5"/>
    <child link="right_l6"/>
    <origin xyz="0 -0.11 0.1053" rpy="-1.57079632679 -0.17453 3.1416"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="4.545" effort="9"/>
    <dynamics damping="5.0" friction="5.0"/>
  </joint>

  <joint name="right_hand" type="fixed">
    <parent link="right_l6"/>
    <child link="right_hand"/>
    <origin xyz="0 0 0.0245" rpy="0 0 1.570796"/>
  </joint>
</robot>
