<?xml version="1.0" encoding="UTF-8"?>
<!--
  Franka Panda (example-robot-data, fixed base) reaching a pose with its tool centre point.

  The target pose points the gripper straight down (roll 180 degrees: this task states its
  angles in degrees), about 12 cm from the home pose. The posture holds the arm's other
  freedom (and the fingers) where it was. Torque, position and velocity limits are on (the
  default, stated here for the record).

  ocra-taskset check tasksets/panda_reaching.xml   (robot="panda" picks the model)
-->
<taskset robot="panda">
  <task name="tcp" type="pose" angles="degrees">
    <params kp="100" weight="10"/>
    <segment>panda_hand_tcp</segment>
    <desired x="0.5" y="0.1" z="0.38" roll="180" pitch="0" yaw="0"/>
  </task>

  <task name="posture" type="fullposture">
    <params kp="10" weight="0.01"/>
  </task>

  <limits torque="true" position="true" velocity="true"/>
</taskset>
