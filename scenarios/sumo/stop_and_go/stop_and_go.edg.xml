<?xml version="1.0" encoding="UTF-8"?>
<!-- one 3.5 m lane per direction everywhere, 50 km/h -->
<edges xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
       xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/edges_file.xsd">
    <edge id="AT" from="A" to="T" numLanes="1" speed="13.89" priority="2" width="3.50"/>
    <edge id="TB" from="T" to="B" numLanes="1" speed="13.89" priority="2" width="3.50"/>
    <edge id="BT" from="B" to="T" numLanes="1" speed="13.89" priority="2" width="3.50"/>
    <edge id="TA" from="T" to="A" numLanes="1" speed="13.89" priority="2" width="3.50"/>
    <edge id="NT" from="N" to="T" numLanes="1" speed="13.89" priority="2" width="3.50"/>
    <edge id="TS" from="T" to="S" numLanes="1" speed="13.89" priority="2" width="3.50"/>
    <edge id="ST" from="S" to="T" numLanes="1" speed="13.89" priority="2" width="3.50"/>
    <edge id="TN" from="T" to="N" numLanes="1" speed="13.89" priority="2" width="3.50"/>
</edges>
