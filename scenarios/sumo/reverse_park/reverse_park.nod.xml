<?xml version="1.0" encoding="UTF-8"?>
<!-- A one-way street (eastbound) with two 3.2 m lanes and kerbside parking on the right. -->
<nodes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
       xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <node id="W" x="-300.00" y="0.00" type="dead_end"/>
    <node id="E" x="500.00" y="0.00" type="dead_end"/>
</nodes>
