<?xml version="1.0" encoding="UTF-8"?>
<routes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
        xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/routes_file.xsd">
    <route id="r_WE" edges="WC CE"/>
    <route id="r_EW" edges="EC CW"/>
    <route id="r_WS" edges="WC CS"/>
    <route id="r_ego" edges="SC CE"/>
    <!-- Main-road traffic with random (Poisson) arrivals; the eastbound stream is the one
         the right-turning ego has to yield to. -->
    <flow id="eastbound" type="car" route="r_WE" begin="0" end="400" period="exp(0.10)"
          departLane="best" departSpeed="max"/>
    <flow id="westbound" type="car" route="r_EW" begin="0" end="400" period="exp(0.10)"
          departLane="best" departSpeed="max"/>
    <flow id="into_side" type="car" route="r_WS" begin="0" end="400" period="exp(0.02)"
          departLane="best" departSpeed="max"/>
    <!-- The ego: 55 m before the stop line at 30 km/h; full stop at the stop sign. -->
    <vehicle id="ego" type="ego" route="r_ego" depart="60.00" departLane="0"
             departPos="130.00" departSpeed="8.33">
        <stop lane="SC_0" endPos="-1.00" duration="2.00"/>
    </vehicle>
</routes>
