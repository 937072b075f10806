<?xml version="1.0" encoding="UTF-8"?>
<!-- Fixed-time signal, 30 s cycle, only 10 s of green for the arterial.
     Links: 0 eastbound, 1 westbound, 2 southbound, 3 northbound. -->
<tlLogics xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
          xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/tllogic_file.xsd">
    <tlLogic id="T" type="static" programID="0" offset="0">
        <phase duration="10" state="GGrr"/>  <!-- arterial green -->
        <phase duration="3" state="yyrr"/>
        <phase duration="2" state="rrrr"/>
        <phase duration="10" state="rrGG"/>  <!-- cross street green -->
        <phase duration="3" state="rryy"/>
        <phase duration="2" state="rrrr"/>
    </tlLogic>
    <connection from="AT" to="TB" fromLane="0" toLane="0" tl="T" linkIndex="0"/>
    <connection from="BT" to="TA" fromLane="0" toLane="0" tl="T" linkIndex="1"/>
    <connection from="NT" to="TS" fromLane="0" toLane="0" tl="T" linkIndex="2"/>
    <connection from="ST" to="TN" fromLane="0" toLane="0" tl="T" linkIndex="3"/>
</tlLogics>
