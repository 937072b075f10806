<?xml version="1.0" encoding="UTF-8"?>
<edges xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
       xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/edges_file.xsd">
    <!-- main road: one 3.5 m lane per direction, 50 km/h, priority over the side road -->
    <edge id="WC" from="W" to="C" numLanes="1" speed="13.89" priority="3" width="3.50"/>
    <edge id="CE" from="C" to="E" numLanes="1" speed="13.89" priority="3" width="3.50"/>
    <edge id="EC" from="E" to="C" numLanes="1" speed="13.89" priority="3" width="3.50"/>
    <edge id="CW" from="C" to="W" numLanes="1" speed="13.89" priority="3" width="3.50"/>
    <!-- side road -->
    <edge id="SC" from="S" to="C" numLanes="1" speed="13.89" priority="1" width="3.50"/>
    <edge id="CS" from="C" to="S" numLanes="1" speed="13.89" priority="1" width="3.50"/>
</edges>
