<?xml version="1.0" ?>
<!-- OCRA-style: flat top-level tasks, point contacts with OCRA's rotated offsets -->
<task name="ComTask" type="CoM">
    <params kp="60.0" weight="10.0" axes="XYZ"/>
</task>
<task name="FullPosture" type="fullPosture">
    <params kp="10.0" weight="0.01"/>
    <joints>
        <joint name="neck_yaw" des="0.3" weight="1.0"/>
        <joint name="torso_yaw" des="0.0" weight="0.5"/>
    </joints>
</task>
<task name="LeftFootContact_FL" type="PointContact">
    <params mu="1.0" margin="0.05"/>
    <segment>l_sole</segment>
    <offset x="0.1065" y="0.041" z="0.0" qw="0.0" qx="0.707107" qy="0.707107" qz="0.0"/>
</task>
<task name="LeftFootContact_FR" type="PointContact">
    <params mu="1.0" margin="0.05"/>
    <segment>l_sole</segment>
    <offset x="0.1065" y="-0.031" z="0.0" qw="0.0" qx="0.707107" qy="0.707107" qz="0.0"/>
</task>
<task name="LeftFootContact_BR" type="PointContact">
    <params mu="1.0" margin="0.05"/>
    <segment>l_sole</segment>
    <offset x="-0.0535" y="-0.031" z="0.0" qw="0.0" qx="0.707107" qy="0.707107" qz="0.0"/>
</task>
<task name="LeftFootContact_BL" type="PointContact">
    <params mu="1.0" margin="0.05"/>
    <segment>l_sole</segment>
    <offset x="-0.0535" y="0.041" z="0.0" qw="0.0" qx="0.707107" qy="0.707107" qz="0.0"/>
</task>
<task name="RightFootContact_FL" type="PointContact">
    <params mu="1.0" margin="0.05"/>
    <segment>r_sole</segment>
    <offset x="0.1065" y="0.031" z="0.0" qw="0.0" qx="-0.707107" qy="-0.707107" qz="0.0"/>
</task>
<task name="RightFootContact_FR" type="PointContact">
    <params mu="1.0" margin="0.05"/>
    <segment>r_sole</segment>
    <offset x="0.1065" y="-0.041" z="0.0" qw="0.0" qx="-0.707107" qy="-0.707107" qz="0.0"/>
</task>
<task name="RightFootContact_BR" type="PointContact">
    <params mu="1.0" margin="0.05"/>
    <segment>r_sole</segment>
    <offset x="-0.0535" y="-0.041" z="0.0" qw="0.0" qx="-0.707107" qy="-0.707107" qz="0.0"/>
</task>
<task name="RightFootContact_BL" type="PointContact">
    <params mu="1.0" margin="0.05"/>
    <segment>r_sole</segment>
    <offset x="-0.0535" y="0.031" z="0.0" qw="0.0" qx="-0.707107" qy="-0.707107" qz="0.0"/>
</task>
<task name="RightHandCartesian" type="cartesian">
    <params kp="40.0" weight="1.0" axes="XYZ"/>
    <segment>r_hand</segment>
    <offset x="0.05"/>
    <desired x="0.28" y="-0.15" z="0.62"/>
</task>
