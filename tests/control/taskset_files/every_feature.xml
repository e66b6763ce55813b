<?xml version="1.0" encoding="UTF-8"?>
<!-- Every element and attribute of the format, for round trips and mutations (iCub). -->
<taskset robot="icub" angles="radians">
  <task name="l_sole" type="planarcontact">
    <params mu="0.4" minNormalForce="1" maxNormalForce="400" hierarchyLevel="0"/>
    <segment>l_sole</segment>
    <offset x="0.1065" y="0.041" z="0"/>
    <offset x="0.1065" y="-0.031" z="0"/>
    <offset x="-0.0535" y="-0.031" z="0"/>
    <offset x="-0.0535" y="0.041" z="0"/>
  </task>
  <!-- no <offset>: the model's sole corners -->
  <task name="r_sole" type="ContactSet">
    <params mu="0.4" hard="true"/>
  <segment>r_sole</segment>
  </task>
  <task name="r_sole_force" type="force">
    <params kp="0.5" ki="2" weight="0.1" components="fz tx ty" active="false"/>
    <contact>r_sole</contact>
    <desired>0 0 150 0 0 0</desired>
    <weights>1 2 2</weights>
  </task>
  <task name="com" type="CoM">
    <params kp="400" kd="35" weight="100" axes="XY" transition="0.5"/>
    <desired x="0.015" y="0.0" z="0.53"/>
    <weights>100 50</weights>
  </task>
  <task name="torso" type="orientation" angles="degrees">
    <params kp="20" weight="1" hierarchyLevel="1"/>
    <segment>chest</segment>
    <desired roll="0" pitch="5" yaw="0"/>
  </task>
  <task name="head" type="pose">
    <params kp="30" weight="2" axes="z" hierarchyLevel="1"/>
    <segment>head</segment>
    <offset>0 0 0.05 1 0 0 0</offset>
    <desired>0.02 0 0.95 0.5 0.5 0.5 0.5</desired>
    <priority over="posture" value="0.7"/>
  </task>
  <task name="r_hand" type="cartesian">
    <params kp="100" weight="100" hierarchyLevel="1"/>
    <segment>r_hand</segment>
    <offset x="0.05"/>
    <desired>0.3 -0.15 0.66</desired>
    <priority over="posture" value="1"/>
    <priority over="neck" value="0.25"/>
  </task>
  <task name="l_toe" type="pointcontact">
    <params mu="0.6" margin="2" hard="false" noMotion="true" kp="1" kd="3" weight="500"
            active="false"/>
    <segment>l_sole</segment>
    <offset x="0.12" y="0.0" z="0" qw="0" qx="0.707107" qy="0.707107" qz="0"/>
  </task>
  <task name="neck" type="partialposture" angles="degrees">
    <params kp="5" weight="0.5" hierarchyLevel="2"/>
    <jointIndexes>22 23</jointIndexes>
    <joints>
      <joint name="neck_yaw" des="10" weight="2"/>
    </joints>
    <desired>0 0 0</desired>
  </task>
  <task name="posture" type="fullposture">
    <params kp="10" weight="0.01" hierarchyLevel="2"/>
    <joints>
      <joint name="torso_yaw" des="0.0" weight="0.1"/>
      <joint index="0" weight="0.05"/>
    </joints>
  </task>
  <task name="arm_torque" type="torque">
    <params weight="0.001" hierarchyLevel="2"/>
    <joints>
      <joint name="l_elbow" des="0.5"/>
      <joint name="l_shoulder_pitch" des="-0.2"/>
    </joints>
  </task>
  <limits torque="true" position="true" velocity="false" horizon="0.2">
    <joint name="torso_yaw" taumax="20" vmax="3"/>
    <joint name="l_elbow" qmin="0.1" qmax="1.7"/>
  </limits>
</taskset>
