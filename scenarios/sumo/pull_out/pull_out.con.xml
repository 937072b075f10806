<?xml version="1.0" encoding="UTF-8"?>
<!-- The parking space only leads into the eastbound lane. -->
<connections xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
             xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/connections_file.xsd">
    <connection from="WP" to="PE" fromLane="0" toLane="0"/>
    <connection from="EP" to="PW" fromLane="0" toLane="0"/>
    <!-- steering out of the space at walking-to-cycling pace (15 km/h) -->
    <connection from="bay" to="PE" fromLane="0" toLane="0" speed="4.17"/>
</connections>
