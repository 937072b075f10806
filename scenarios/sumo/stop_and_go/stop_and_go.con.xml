<?xml version="1.0" encoding="UTF-8"?>
<!-- straight movements only -->
<connections xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
             xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/connections_file.xsd">
    <connection from="AT" to="TB" fromLane="0" toLane="0"/>
    <connection from="BT" to="TA" fromLane="0" toLane="0"/>
    <connection from="NT" to="TS" fromLane="0" toLane="0"/>
    <connection from="ST" to="TN" fromLane="0" toLane="0"/>
</connections>
