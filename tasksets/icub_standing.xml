<?xml version="1.0" encoding="UTF-8"?>
<!--
  iCub standing on both feet (icub-models iCubGazeboV2_5, floating base).

  Both soles are flat contacts through their four corners (friction 0.3, at least 2.5 N on
  each corner: with none, the QP moves the centre of pressure onto a sole edge and the foot
  rolls under a push; docs/simulation.md shows it measured in MuJoCo); the CoM, the
  chest orientation, the posture and both hands hold where they are when the task set is
  added (no <desired>), so the robot stays still until a client moves a target.
  Weights: CoM 100 and hands 100 dominate, the torso 1 and the posture 0.01 only use the
  remaining freedom.

  ocra-taskset check tasksets/icub_standing.xml
-->
<taskset robot="icub">
  <task name="l_sole" type="planarcontact">
    <params mu="0.3" minNormalForce="2.5"/>
    <segment>l_sole</segment>
    <offset x="0.1065" y="0.041" z="0"/>
    <offset x="0.1065" y="-0.031" z="0"/>
    <offset x="-0.0535" y="-0.031" z="0"/>
    <offset x="-0.0535" y="0.041" z="0"/>
  </task>
  <task name="r_sole" type="planarcontact">
    <params mu="0.3" minNormalForce="2.5"/>
    <segment>r_sole</segment>
    <offset x="0.1065" y="0.031" z="0"/>
    <offset x="0.1065" y="-0.041" z="0"/>
    <offset x="-0.0535" y="-0.041" z="0"/>
    <offset x="-0.0535" y="0.031" z="0"/>
  </task>

  <task name="com" type="com">
    <params kp="400" weight="100"/>
  </task>

  <!-- this iCub variant has no 'torso' frame: the chest carries the torso orientation -->
  <task name="torso" type="orientation">
    <params kp="20" weight="1"/>
    <segment>chest</segment>
  </task>

  <task name="posture" type="fullposture">
    <params kp="10" weight="0.01"/>
  </task>

  <task name="r_hand" type="cartesian">
    <params kp="100" weight="100"/>
    <segment>r_hand</segment>
  </task>
  <task name="l_hand" type="cartesian">
    <params kp="100" weight="100"/>
    <segment>l_hand</segment>
  </task>
</taskset>
