<?xml version="1.0" encoding="UTF-8"?>
<!-- Through traffic on both carriageways and the one intended U-turn (inner eastbound lane
     to outer westbound lane, on a semicircle). netconvert builds no other turnarounds (no-turnarounds). -->
<connections xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
             xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/connections_file.xsd">
    <connection from="e_in" to="e_out" fromLane="0" toLane="0"/>
    <connection from="e_in" to="e_out" fromLane="1" toLane="1"/>
    <!-- the U-turn follows a semicircle of radius 7.5 m around (-6, 1.75) -->
    <connection from="e_in" to="w_out" fromLane="1" toLane="0"
                shape="-6.00,-5.75 -4.70,-5.64 -3.43,-5.30 -2.25,-4.75 -1.18,-4.00 -0.25,-3.07 0.50,-2.00 1.05,-0.82 1.39,0.45 1.50,1.75 1.39,3.05 1.05,4.32 0.50,5.50 -0.25,6.57 -1.18,7.50 -2.25,8.25 -3.43,8.80 -4.70,9.14 -6.00,9.25"/>
    <connection from="w_in" to="w_out" fromLane="0" toLane="0"/>
    <connection from="w_in" to="w_out" fromLane="1" toLane="1"/>
</connections>
