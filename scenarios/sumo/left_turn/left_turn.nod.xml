<?xml version="1.0" encoding="UTF-8"?>
<!-- Signalised crossroads. The ego comes from the south and turns left (west); oncoming
     traffic from the north has right of way over the permissive left turn. -->
<nodes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
       xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <node id="N" x="0.00" y="250.00" type="dead_end"/>
    <node id="S" x="0.00" y="-250.00" type="dead_end"/>
    <node id="E" x="500.00" y="0.00" type="dead_end"/>
    <node id="W" x="-500.00" y="0.00" type="dead_end"/>
    <node id="C" x="0.00" y="0.00" type="traffic_light" tl="C" radius="9.00"/>
</nodes>
