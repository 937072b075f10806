<?xml version="1.0" encoding="UTF-8"?>
<routes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
        xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/routes_file.xsd">
    <route id="r_east" edges="e_in e_out"/>
    <route id="r_west" edges="w_in w_out"/>
    <route id="r_ego" edges="e_in w_out"/>
    <!-- westbound traffic in both lanes: the stream the U-turning ego has to cross -->
    <flow id="westbound" type="car" route="r_west" begin="0" end="400" period="exp(0.14)"
          departLane="random" departSpeed="max"/>
    <!-- eastbound through traffic in the outer lane, passing the waiting ego -->
    <flow id="eastbound" type="car" route="r_east" begin="0" end="400" period="exp(0.12)"
          departLane="0" departSpeed="max"/>
    <!-- The ego: in the inner lane, 110 m before the opening at 50 km/h. -->
    <vehicle id="ego" type="ego" route="r_ego" depart="60.00" departLane="1"
             departPos="284.00" departSpeed="13.89"/>
</routes>
