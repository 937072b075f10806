<?xml version="1.0" encoding="UTF-8"?>
<!-- Edge shapes end at the junction border (x = -18 on the approach side, x = -4 on the
     departure side), so the merge (the junction) is 14 m long: the length over which a
     driver steers out of a parking space in one smooth S. -->
<edges xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
       xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/edges_file.xsd">
    <edge id="WP" from="W" to="P" numLanes="1" speed="13.89" priority="3" width="3.50"
          shape="-400.00,0.00 -18.00,0.00"/>
    <edge id="PE" from="P" to="E" numLanes="1" speed="13.89" priority="3" width="3.50"
          shape="-4.00,0.00 600.00,0.00"/>
    <edge id="EP" from="E" to="P" numLanes="1" speed="13.89" priority="3" width="3.50"
          shape="600.00,0.00 -4.00,0.00"/>
    <edge id="PW" from="P" to="W" numLanes="1" speed="13.89" priority="3" width="3.50"
          shape="-18.00,0.00 -400.00,0.00"/>
    <!-- the parking space: 12 m of kerbside lane, walking pace -->
    <edge id="bay" from="B" to="P" numLanes="1" speed="2.78" priority="1" width="2.20"
          shape="-30.00,-3.35 -18.00,-3.35"/>
</edges>
