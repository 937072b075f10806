<?xml version="1.0" encoding="UTF-8"?>
<!-- Kerbside parking next to the right lane (2.2 m wide, so a space centre lies 2.7 m to
     the right of the lane centre): a parked car in front of the free space and one behind
     it. The free space between them (lane positions 234.9 .. 241.9 m) is where the
     scripted reversing ends. -->
<additional xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
            xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/additional_file.xsd">
    <parkingArea id="space_front" lane="street_0" startPos="242.40" endPos="248.40"
                 roadsideCapacity="1" width="2.20"/>
    <parkingArea id="space_rear" lane="street_0" startPos="228.40" endPos="234.40"
                 roadsideCapacity="1" width="2.20"/>
</additional>
