<?xml version="1.0" encoding="UTF-8"?>
<!--
  iCub standing, as icub_standing.xml, with priority levels for a hierarchical controller
  (HocraController, or the hybrid controller with binary priorities):

    level 0: both sole contacts and the CoM (balance first),
    level 1: both hands and the torso orientation,
    level 2: the posture (whatever freedom is left).

  Within a level the weights trade the tasks off. The weighted controller (WocraController)
  ignores the levels and then behaves as with icub_standing.xml.

  ocra-taskset check tasksets/icub_hierarchical.xml
-->
<taskset robot="icub">
  <task name="l_sole" type="planarcontact">
    <params mu="0.3" hierarchyLevel="0"/>
    <segment>l_sole</segment>
    <offset x="0.1065" y="0.041" z="0"/>
    <offset x="0.1065" y="-0.031" z="0"/>
    <offset x="-0.0535" y="-0.031" z="0"/>
    <offset x="-0.0535" y="0.041" z="0"/>
  </task>
  <task name="r_sole" type="planarcontact">
    <params mu="0.3" hierarchyLevel="0"/>
    <segment>r_sole</segment>
    <offset x="0.1065" y="0.031" z="0"/>
    <offset x="0.1065" y="-0.041" z="0"/>
    <offset x="-0.0535" y="-0.041" z="0"/>
    <offset x="-0.0535" y="0.031" z="0"/>
  </task>

  <task name="com" type="com">
    <params kp="400" weight="100" hierarchyLevel="0"/>
  </task>

  <!-- this iCub variant has no 'torso' frame: the chest carries the torso orientation -->
  <task name="torso" type="orientation">
    <params kp="20" weight="1" hierarchyLevel="1"/>
    <segment>chest</segment>
  </task>

  <task name="posture" type="fullposture">
    <params kp="10" weight="0.01" hierarchyLevel="2"/>
  </task>

  <task name="r_hand" type="cartesian">
    <params kp="100" weight="100" hierarchyLevel="1"/>
    <segment>r_hand</segment>
  </task>
  <task name="l_hand" type="cartesian">
    <params kp="100" weight="100" hierarchyLevel="1"/>
    <segment>l_hand</segment>
  </task>
</taskset>
