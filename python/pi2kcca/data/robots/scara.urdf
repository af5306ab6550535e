<?xml version="1.0"?>
<!--
  The SCARA arm of the paper's Sections 5.1 and 5.2, written for pi2kcca.

  Geometry. The paper gives three revolute joints q1, q2, q3 and one prismatic joint q4, and two
  start/end pairs: q = (0, 0, 0) -> (20, 0, 0) cm and q = (0.7068, 1.1796, 0) -> (4.5, 16, 0) cm.
  Both are met by a planar two-link arm with l1 = l2 = 0.10 m (x = l1 cos q1 + l2 cos(q1 + q2),
  y = l1 sin q1 + l2 sin(q1 + q2)); see docs/robots.md. q1 and q2 turn about z at the base and
  at the elbow; q3 (wrist roll) turns about z at the end of link 2, on the tool axis, so it moves
  no position; q4 moves the tool along z. With every joint at 0 the tool is at (0.20, 0, 0) m,
  the paper's start point, and the paper's working height z = 0 is q4 = 0.

  Limits. The paper gives none; these are our choice, chosen so that every configuration the
  paper uses (q1 in [0, 0.71], q2 in [0, 1.18], q3 = q4 = 0) lies well inside them:
  - q1, q2: +-2.5 rad (+-143 deg). Two revolute joints short of a full turn; q2 stops 0.64 rad
    before link 2 would fold back onto link 1. Both elbow branches (q2 > 0 and q2 < 0) exist.
  - q3: +-pi rad, one full turn of the wrist.
  - q4: +-0.10 m, a 0.20 m quill stroke with the paper's working height in its middle.
  - Velocity limits: 3 rad/s for q1 and q2, 6 rad/s for q3, 0.5 m/s for q4: our choice, well
    above what the paper's 0.7 to 1.2 rad movements over several seconds need.

  Dynamics (for the MuJoCo simulation, docs/simulation.md). The paper gives none and no SCARA of
  this size has published values: these are our own choice, a small desktop SCARA with
  aluminium links, motor and gearbox inertia ignored, no joint damping or friction.
  - link1: 0.5 kg, a 0.10 x 0.03 x 0.03 m bar, centre of mass at its middle (0.05, 0, 0).
  - link2: 0.4 kg, the same bar.
  - link3 (the wrist and the quill's housing): 0.2 kg, a cylinder of radius 0.02 m, 0.05 m long,
    on the tool axis.
  - tool (the quill and a light tool): 0.1 kg, a rod of radius 0.01 m, 0.15 m long, on the axis.
  Each inertia is that solid's about its centre of mass (box: m (b^2 + c^2) / 12; cylinder:
  m r^2 / 2 about its axis, m (3 r^2 + h^2) / 12 across it). Gravity acts along -z, the joint
  axes: it loads only q4.
  - Effort limits (our choice, a small stepper or servo with a gearbox per joint): q1 2.0 N m,
    q2 1.0 N m, q3 0.2 N m, q4 10 N (the tool weighs 0.98 N).
-->
<robot name="scara">
  <link name="base_link"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="7.5e-05" ixy="0" ixz="0" iyy="0.00045417" iyz="0" izz="0.00045417"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="6.0e-05" ixy="0" ixz="0" iyy="0.00036333" iyz="0" izz="0.00036333"/>
    </inertial>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="6.1667e-05" ixy="0" ixz="0" iyy="6.1667e-05" iyz="0" izz="4.0e-05"/>
    </inertial>
  </link>
  <link name="tool">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.00019" ixy="0" ixz="0" iyy="0.00019" iyz="0" izz="5.0e-06"/>
    </inertial>
  </link>

  <joint name="q1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" velocity="3.0" effort="2.0"/>
  </joint>

  <!-- l1 = 0.10 m from the shoulder axis to the elbow axis. -->
  <joint name="q2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.10 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" velocity="3.0" effort="1.0"/>
  </joint>

  <!-- l2 = 0.10 m from the elbow axis to the wrist (tool) axis. -->
  <joint name="q3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.10 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265359" upper="3.14159265359" velocity="6.0" effort="0.2"/>
  </joint>

  <joint name="q4" type="prismatic">
    <parent link="link3"/>
    <child link="tool"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.10" upper="0.10" velocity="0.5" effort="10.0"/>
  </joint>
</robot>
