<?xml version="1.0" encoding="UTF-8"?>
<routes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
        xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/routes_file.xsd">
    <route id="r_east" edges="AT TB"/>
    <route id="r_west" edges="BT TA"/>
    <route id="r_south" edges="NT TS"/>
    <route id="r_north" edges="ST TN"/>
    <!-- eastbound demand (about 800 veh/h) above what 10 s of green per 30 s serve -->
    <flow id="eastbound" type="car" route="r_east" begin="0" end="400" period="exp(0.22)"
          departLane="best" departSpeed="max"/>
    <flow id="westbound" type="car" route="r_west" begin="0" end="400" period="exp(0.08)"
          departLane="best" departSpeed="max"/>
    <flow id="southbound" type="car" route="r_south" begin="0" end="400" period="exp(0.10)"
          departLane="best" departSpeed="max"/>
    <flow id="northbound" type="car" route="r_north" begin="0" end="400" period="exp(0.10)"
          departLane="best" departSpeed="max"/>
    <!-- The ego joins the eastbound stream 250 m before the signal at 50 km/h. -->
    <vehicle id="ego" type="ego" route="r_east" depart="150.00" departLane="0"
             departPos="540.00" departSpeed="13.89"/>
</routes>
