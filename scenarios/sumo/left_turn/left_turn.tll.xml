<?xml version="1.0" encoding="UTF-8"?>
<!-- Fixed-time two-phase signal, 65 s cycle. Left turns are permissive ('g': green, but
     yield to oncoming traffic). Link order per arm: right, straight, left;
     arms in the order south, east, north, west. -->
<tlLogics xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
          xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/tllogic_file.xsd">
    <tlLogic id="C" type="static" programID="0" offset="0">
        <phase duration="25" state="rrrGGgrrrGGg"/>  <!-- east-west green -->
        <phase duration="3" state="rrryyyrrryyy"/>
        <phase duration="2" state="rrrrrrrrrrrr"/>
        <phase duration="30" state="GGgrrrGGgrrr"/>  <!-- north-south green -->
        <phase duration="3" state="yyyrrryyyrrr"/>
        <phase duration="2" state="rrrrrrrrrrrr"/>
    </tlLogic>
    <connection from="SC" to="CE" fromLane="0" toLane="0" tl="C" linkIndex="0"/>
    <connection from="SC" to="CN" fromLane="0" toLane="0" tl="C" linkIndex="1"/>
    <connection from="SC" to="CW" fromLane="0" toLane="0" tl="C" linkIndex="2"/>
    <connection from="EC" to="CN" fromLane="0" toLane="0" tl="C" linkIndex="3"/>
    <connection from="EC" to="CW" fromLane="0" toLane="0" tl="C" linkIndex="4"/>
    <connection from="EC" to="CS" fromLane="0" toLane="0" tl="C" linkIndex="5"/>
    <connection from="NC" to="CW" fromLane="0" toLane="0" tl="C" linkIndex="6"/>
    <connection from="NC" to="CS" fromLane="0" toLane="0" tl="C" linkIndex="7"/>
    <connection from="NC" to="CE" fromLane="0" toLane="0" tl="C" linkIndex="8"/>
    <connection from="WC" to="CS" fromLane="0" toLane="0" tl="C" linkIndex="9"/>
    <connection from="WC" to="CE" fromLane="0" toLane="0" tl="C" linkIndex="10"/>
    <connection from="WC" to="CN" fromLane="0" toLane="0" tl="C" linkIndex="11"/>
</tlLogics>
