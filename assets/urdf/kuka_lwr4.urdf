<?xml version="1.0"?>
<!-- KUKA LWR 4+, written for cdsim from the numbers in shared/reference/lwr4.md.
     Every joint origin is a pure +z offset (rpy 0); at q = 0 the arm points up and the flange
     frame sits at (0, 0, 1.1785) m with identity rotation. Masses: CAD-derived per-link values;
     inertias: solid cylinders r = 0.07 m of the link length, centre of mass at mid-link.
     Collision shapes are primitives only (no meshes). -->
<robot name="kuka_lwr4">
  <link name="lwr_base_link">
    <inertial>
      <origin xyz="0 0 0.05500" rpy="0 0 0"/>
      <mass value="1.21"/>
      <inertia ixx="0.00270233" ixy="0" ixz="0" iyy="0.00270233" iyz="0" izz="0.0029645"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.055" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.11"/></geometry>
    </collision>
  </link>
  <link name="lwr_link_1">
    <inertial>
      <origin xyz="0 0 0.10025" rpy="0 0 0"/>
      <mass value="2.3"/>
      <inertia ixx="0.0105225" ixy="0" ixz="0" iyy="0.0105225" iyz="0" izz="0.005635"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.10025" rpy="0 0 0"/>
      <geometry><capsule radius="0.07" length="0.20050"/></geometry>
    </collision>
  </link>
  <joint name="lwr_joint_1" type="revolute">
    <parent link="lwr_base_link"/>
    <child link="lwr_link_1"/>
    <origin xyz="0 0 0.11" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" velocity="1.91986" effort="176"/>
  </joint>
  <link name="lwr_link_2">
    <inertial>
      <origin xyz="0 0 0.10000" rpy="0 0 0"/>
      <mass value="2.3"/>
      <inertia ixx="0.0104842" ixy="0" ixz="0" iyy="0.0104842" iyz="0" izz="0.005635"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.10000" rpy="0 0 0"/>
      <geometry><capsule radius="0.07" length="0.20000"/></geometry>
    </collision>
  </link>
  <joint name="lwr_joint_2" type="revolute">
    <parent link="lwr_link_1"/>
    <child link="lwr_link_2"/>
    <origin xyz="0 0 0.2005" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.094395" upper="2.094395" velocity="1.91986" effort="176"/>
  </joint>
  <link name="lwr_link_3">
    <inertial>
      <origin xyz="0 0 0.10000" rpy="0 0 0"/>
      <mass value="2.3"/>
      <inertia ixx="0.0104842" ixy="0" ixz="0" iyy="0.0104842" iyz="0" izz="0.005635"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.10000" rpy="0 0 0"/>
      <geometry><capsule radius="0.07" length="0.20000"/></geometry>
    </collision>
  </link>
  <joint name="lwr_joint_3" type="revolute">
    <parent link="lwr_link_2"/>
    <child link="lwr_link_3"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" velocity="2.23402" effort="100"/>
  </joint>
  <link name="lwr_link_4">
    <inertial>
      <origin xyz="0 0 0.10000" rpy="0 0 0"/>
      <mass value="2.3"/>
      <inertia ixx="0.0104842" ixy="0" ixz="0" iyy="0.0104842" iyz="0" izz="0.005635"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.10000" rpy="0 0 0"/>
      <geometry><capsule radius="0.07" length="0.20000"/></geometry>
    </collision>
  </link>
  <joint name="lwr_joint_4" type="revolute">
    <parent link="lwr_link_3"/>
    <child link="lwr_link_4"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.094395" upper="2.094395" velocity="2.23402" effort="100"/>
  </joint>
  <link name="lwr_link_5">
    <inertial>
      <origin xyz="0 0 0.09500" rpy="0 0 0"/>
      <mass value="1.6"/>
      <inertia ixx="0.00677333" ixy="0" ixz="0" iyy="0.00677333" iyz="0" izz="0.00392"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.09500" rpy="0 0 0"/>
      <geometry><capsule radius="0.07" length="0.19000"/></geometry>
    </collision>
  </link>
  <joint name="lwr_joint_5" type="revolute">
    <parent link="lwr_link_4"/>
    <child link="lwr_link_5"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" velocity="3.56047" effort="100"/>
  </joint>
  <link name="lwr_link_6">
    <inertial>
      <origin xyz="0 0 0.03900" rpy="0 0 0"/>
      <mass value="1.49"/>
      <inertia ixx="0.00258068" ixy="0" ixz="0" iyy="0.00258068" iyz="0" izz="0.0036505"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.08"/></geometry>
    </collision>
  </link>
  <joint name="lwr_joint_6" type="revolute">
    <parent link="lwr_link_5"/>
    <child link="lwr_link_6"/>
    <origin xyz="0 0 0.19" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.094395" upper="2.094395" velocity="3.21141" effort="38"/>
  </joint>
  <link name="lwr_link_7">
    <inertial>
      <origin xyz="0 0 -0.01500" rpy="0 0 0"/>
      <mass value="0.11"/>
      <inertia ixx="5.225e-05" ixy="0" ixz="0" iyy="5.225e-05" iyz="0" izz="8.8e-05"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.015" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.03"/></geometry>
    </collision>
  </link>
  <joint name="lwr_joint_7" type="revolute">
    <parent link="lwr_link_6"/>
    <child link="lwr_link_7"/>
    <origin xyz="0 0 0.078" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" velocity="3.21141" effort="38"/>
  </joint>
  <link name="lwr_flange">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/>
    </inertial>
  </link>
  <joint name="lwr_flange_joint" type="fixed">
    <parent link="lwr_link_7"/>
    <child link="lwr_flange"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
