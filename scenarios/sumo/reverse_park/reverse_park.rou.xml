<?xml version="1.0" encoding="UTF-8"?>
<routes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
        xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/routes_file.xsd">
    <route id="r_street" edges="street"/>
    <!-- the two parked cars drive to their places at the start and stay there -->
    <vehicle id="parked_rear" type="parked" route="r_street" depart="0.00" departLane="0"
             departPos="150.00" departSpeed="0.00">
        <stop parkingArea="space_rear" parking="true" duration="100000"/>
    </vehicle>
    <vehicle id="parked_front" type="parked" route="r_street" depart="0.00" departLane="0"
             departPos="170.00" departSpeed="0.00">
        <stop parkingArea="space_front" parking="true" duration="100000"/>
    </vehicle>
    <!-- traffic in both lanes; cars in the right lane have to pass the stopped ego -->
    <flow id="right_lane" type="car" route="r_street" begin="10" end="400" period="exp(0.20)"
          departLane="0" departSpeed="max"/>
    <flow id="left_lane" type="car" route="r_street" begin="10" end="400" period="exp(0.15)"
          departLane="1" departSpeed="max"/>
    <!-- The ego: in the right lane at 40 km/h, stops beside the car in front of the free
         space (front bumper at 250 m). What follows the stop is scripted in Python. -->
    <vehicle id="ego" type="ego" route="r_street" depart="60.00" departLane="0"
             departPos="130.00" departSpeed="11.11">
        <stop lane="street_0" endPos="250.00" duration="100000"/>
    </vehicle>
</routes>
