<?xml version="1.0" encoding="UTF-8"?>
<routes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
        xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/routes_file.xsd">
    <route id="r_east" edges="WP PE"/>
    <route id="r_west" edges="EP PW"/>
    <route id="r_ego" edges="bay PE"/>
    <!-- eastbound: the stream the ego pulls out into -->
    <flow id="eastbound" type="car" route="r_east" begin="0" end="400" period="exp(0.12)"
          departLane="best" departSpeed="max"/>
    <flow id="westbound" type="car" route="r_west" begin="0" end="400" period="exp(0.10)"
          departLane="best" departSpeed="max"/>
    <!-- The ego: parked, its front 1 m short of the end of the space, standing. -->
    <vehicle id="ego" type="ego" route="r_ego" depart="60.00" departLane="0"
             departPos="11.00" departSpeed="0.00"/>
</routes>
