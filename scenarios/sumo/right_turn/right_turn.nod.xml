<?xml version="1.0" encoding="UTF-8"?>
<!-- T-junction: a main road (west-east) and a side road from the south that ends at a stop
     line. The ego comes up the side road, stops, and turns right (east) into the main road. -->
<nodes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
       xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <node id="W" x="-300.00" y="0.00" type="dead_end"/>
    <node id="E" x="500.00" y="0.00" type="dead_end"/>
    <node id="S" x="0.00" y="-200.00" type="dead_end"/>
    <!-- The side road yields (minor links). The stop sign's full stop is a stop of the ego
         at the stop line in the route file: with type="priority_stop" SUMO 1.28 keeps a
         vehicle that has stopped waiting for every approaching main-road vehicle, however
         far away (observed: a single car 280 m away at 15 m/s), which no driver does. -->
    <node id="C" x="0.00" y="0.00" type="priority" radius="8.00"/>
</nodes>
