<?xml version="1.0" encoding="UTF-8"?>
<!-- A signalised crossing of an arterial (west-east) with a cross street. The eastbound
     arterial gets more traffic than its short green can serve, so a queue builds up in
     front of the signal and the ego creeps forward in it, one cycle at a time. -->
<nodes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
       xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <node id="A" x="-800.00" y="0.00" type="dead_end"/>
    <node id="B" x="400.00" y="0.00" type="dead_end"/>
    <node id="N" x="0.00" y="200.00" type="dead_end"/>
    <node id="S" x="0.00" y="-200.00" type="dead_end"/>
    <node id="T" x="0.00" y="0.00" type="traffic_light" tl="T"/>
</nodes>
