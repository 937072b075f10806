<?xml version="1.0" encoding="UTF-8"?>
<!-- Street with one 3.5 m lane per direction and a kerbside parking space on the right of
     the eastbound lane. The parking space is the short edge "bay" (a 2.2 m wide lane whose
     centre is 2.7 m right of the eastbound lane centre); the junction P is where a car
     leaving the space merges into the lane. -->
<nodes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
       xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <node id="W" x="-400.00" y="0.00" type="dead_end"/>
    <node id="E" x="600.00" y="0.00" type="dead_end"/>
    <node id="B" x="-30.00" y="-3.35" type="dead_end"/>
    <node id="P" x="0.00" y="0.00" type="priority"/>
</nodes>
