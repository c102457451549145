<?xml version="1.0"?>
<!-- OSCAR-6: an anthropomorphic six-joint arm of about 1 m reach, after the OSCAR robot of
     van der Smagt (1997): base rotation, shoulder, elbow, and a three-joint wrist carrying a
     camera. All joints point straight up at zero. Geometry only: the simulator ignores meshes
     and inertias, and drives every joint with the PID of gannet-sim. -->
<robot name="oscar6">
  <link name="base"/>
  <link name="turret"/>
  <link name="upper_arm"/>
  <link name="forearm"/>
  <link name="wrist_1"/>
  <link name="wrist_2"/>
  <link name="flange"/>
  <link name="camera_mount"/>
  <joint name="base_rotation" type="revolute">
    <parent link="base"/><child link="turret"/>
    <origin xyz="0 0 0.30" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" velocity="1.5" effort="100"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="turret"/><child link="upper_arm"/>
    <origin xyz="0 0 0.20" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="1.6" velocity="1.5" effort="100"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0 0 0.50" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.2" upper="2.6" velocity="1.5" effort="60"/>
  </joint>
  <joint name="wrist_roll" type="revolute">
    <parent link="forearm"/><child link="wrist_1"/>
    <origin xyz="0 0 0.45" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" velocity="3.0" effort="20"/>
  </joint>
  <joint name="wrist_pitch" type="revolute">
    <parent link="wrist_1"/><child link="wrist_2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="3.1" velocity="3.0" effort="20"/>
  </joint>
  <joint name="flange_roll" type="revolute">
    <parent link="wrist_2"/><child link="flange"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" velocity="3.0" effort="20"/>
  </joint>
  <joint name="camera_fixed" type="fixed">
    <parent link="flange"/><child link="camera_mount"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
  </joint>
</robot>
