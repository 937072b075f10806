<?xml version="1.0" encoding="UTF-8"?>
<!-- All twelve movements (right, straight, left from each arm), no U-turns. -->
<connections xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
             xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/connections_file.xsd">
    <connection from="SC" to="CE" fromLane="0" toLane="0"/>
    <connection from="SC" to="CN" fromLane="0" toLane="0"/>
    <connection from="SC" to="CW" fromLane="0" toLane="0"/>
    <connection from="EC" to="CN" fromLane="0" toLane="0"/>
    <connection from="EC" to="CW" fromLane="0" toLane="0"/>
    <connection from="EC" to="CS" fromLane="0" toLane="0"/>
    <connection from="NC" to="CW" fromLane="0" toLane="0"/>
    <connection from="NC" to="CS" fromLane="0" toLane="0"/>
    <connection from="NC" to="CE" fromLane="0" toLane="0"/>
    <connection from="WC" to="CS" fromLane="0" toLane="0"/>
    <connection from="WC" to="CE" fromLane="0" toLane="0"/>
    <connection from="WC" to="CN" fromLane="0" toLane="0"/>
</connections>
