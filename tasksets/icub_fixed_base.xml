<?xml version="1.0" encoding="UTF-8"?>
<!--
  iCub with its base fixed to the world (load_model(floating_base=False)): posture and both
  hands. The world frame is iCub's root_link (x backwards, z up), so the hands, in front of
  the robot, have negative x. Each hand goes about 6 cm up and out; the posture keeps every
  other joint where it was, the arms' joints weighted ten times less than the rest so that
  the arms are free to reach.

  ocra-taskset check tasksets/icub_fixed_base.xml   (robot="icub-fixed" picks the model)
-->
<taskset robot="icub-fixed">
  <task name="posture" type="fullposture">
    <params kp="10" weight="0.01"/>
    <joints>
      <joint name="l_shoulder_pitch" weight="0.001"/>
      <joint name="l_shoulder_roll" weight="0.001"/>
      <joint name="l_shoulder_yaw" weight="0.001"/>
      <joint name="l_elbow" weight="0.001"/>
      <joint name="r_shoulder_pitch" weight="0.001"/>
      <joint name="r_shoulder_roll" weight="0.001"/>
      <joint name="r_shoulder_yaw" weight="0.001"/>
      <joint name="r_elbow" weight="0.001"/>
    </joints>
  </task>

  <task name="r_hand" type="cartesian">
    <params kp="100" weight="100"/>
    <segment>r_hand</segment>
    <desired x="-0.26" y="0.21" z="0.05"/>
  </task>
  <task name="l_hand" type="cartesian">
    <params kp="100" weight="100"/>
    <segment>l_hand</segment>
    <desired x="-0.26" y="-0.21" z="0.05"/>
  </task>
</taskset>
