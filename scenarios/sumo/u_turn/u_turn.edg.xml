<?xml version="1.0" encoding="UTF-8"?>
<!-- Edge shapes end 6 m short of the median opening's centre line so that the opening
     (the junction) is 12 m long; lanes lie to the right of each edge line. 70 km/h. -->
<edges xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
       xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/edges_file.xsd">
    <edge id="e_in" from="We" to="M" numLanes="2" speed="19.44" priority="3" width="3.50"
          shape="-400.00,-4.00 -6.00,-4.00"/>
    <edge id="e_out" from="M" to="Ee" numLanes="2" speed="19.44" priority="3" width="3.50"
          shape="6.00,-4.00 400.00,-4.00"/>
    <edge id="w_in" from="Ew" to="M" numLanes="2" speed="19.44" priority="3" width="3.50"
          shape="400.00,4.00 6.00,4.00"/>
    <edge id="w_out" from="M" to="Ww" numLanes="2" speed="19.44" priority="3" width="3.50"
          shape="-6.00,4.00 -600.00,4.00"/>
</edges>
