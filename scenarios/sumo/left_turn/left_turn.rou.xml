<?xml version="1.0" encoding="UTF-8"?>
<routes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
        xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/routes_file.xsd">
    <route id="r_NS" edges="NC CS"/>
    <route id="r_NE" edges="NC CE"/>
    <route id="r_SN" edges="SC CN"/>
    <route id="r_EW" edges="EC CW"/>
    <route id="r_WE" edges="WC CE"/>
    <route id="r_ego" edges="SC CW"/>
    <!-- oncoming traffic (north to south, and turning left into the east arm) -->
    <flow id="oncoming" type="car" route="r_NS" begin="0" end="400" period="exp(0.12)"
          departLane="best" departSpeed="max"/>
    <flow id="oncoming_left" type="car" route="r_NE" begin="0" end="400" period="exp(0.03)"
          departLane="best" departSpeed="max"/>
    <!-- traffic behind the ego and the cross traffic on the east-west phase -->
    <flow id="northbound" type="car" route="r_SN" begin="0" end="400" period="exp(0.06)"
          departLane="best" departSpeed="max"/>
    <flow id="westbound" type="car" route="r_EW" begin="0" end="400" period="exp(0.12)"
          departLane="best" departSpeed="max"/>
    <flow id="eastbound" type="car" route="r_WE" begin="0" end="400" period="exp(0.12)"
          departLane="best" departSpeed="max"/>
    <!-- The ego: 80 m before the stop line at 40 km/h, arriving at the end of the red
         (the north-south green starts at t = 95 s). -->
    <vehicle id="ego" type="ego" route="r_ego" depart="85.00" departLane="0"
             departPos="150.00" departSpeed="11.11"/>
</routes>
