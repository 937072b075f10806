<?xml version="1.0" encoding="UTF-8"?>
<!-- Divided road: two carriageways of two 3.5 m lanes each with an 8 m median (edge lines
     at y = -4 and y = +4, lanes to the right of them) and an unsignalised median opening
     around x = 0: the junction M, whose shape is given explicitly (the opening and both
     carriageways across it, 12 m long). The ego drives east in the inner lane and
     U-turns into the outer westbound lane on a 7.5 m radius (see u_turn.con.xml),
     yielding to the westbound traffic in both lanes. -->
<nodes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
       xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/nodes_file.xsd">
    <node id="We" x="-400.00" y="-4.00" type="dead_end"/>
    <node id="Ee" x="400.00" y="-4.00" type="dead_end"/>
    <node id="Ew" x="400.00" y="4.00" type="dead_end"/>
    <node id="Ww" x="-600.00" y="4.00" type="dead_end"/>
    <node id="M" x="0.00" y="0.00" type="priority"
          shape="-6.00,-11.00 6.00,-11.00 6.00,11.00 -6.00,11.00"/>
</nodes>
