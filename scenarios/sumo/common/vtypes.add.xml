<?xml version="1.0" encoding="UTF-8"?>
<!-- Vehicle types shared by all WMDS SUMO scenarios (see ../README.md). -->
<additional xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
            xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/additional_file.xsd">
    <!-- The ego car: Extended IDM (Salles et al. 2020) without any driver noise so that its
         longitudinal motion is smooth and repeatable: jerk-limited acceleration ramps
         (jerkmax), sigma 0, no speed deviation, no estimation errors (sigmaleader, sigmagap,
         sigmaerror 0). impatience 0.3: SUMO estimates the time a car standing at a minor
         link needs to clear the junction very conservatively (with impatience 0 it lets
         gaps of more than 10 s pass when main-road cars drive faster than the limit); a
         little impatience makes it take the gaps a careful driver takes. -->
    <vType id="ego" vClass="passenger" length="4.50" width="1.80" minGap="2.50"
           accel="2.0" decel="2.5" emergencyDecel="6.0" apparentDecel="2.5"
           sigma="0" speedFactor="1.0" speedDev="0" impatience="0.3" tau="1.2"
           carFollowModel="EIDM" stepping="0.25" jerkmax="2.5" epsilonacc="1.0"
           taccmax="1.2" Mflatness="2.0" Mbegin="0.7" sigmaleader="0" sigmagap="0"
           sigmaerror="0" treaction="0" tpreview="4" tPersDrive="3" tPersEstimate="10"
           ccoolness="0.99"
           jmTimegapMinor="1.5" jmIgnoreKeepClearTime="-1"
           lcStrategic="1.0" lcCooperative="0" lcSpeedGain="0" lcKeepRight="0"
           color="1,0,0"/>
    <!-- Surrounding traffic: Krauss with driver imperfection and a spread of desired speeds;
         the random draws come from SUMO's seed (the scenario seed). -->
    <vType id="car" vClass="passenger" length="4.50" width="1.80" minGap="2.50"
           accel="2.6" decel="4.5" sigma="0.5" speedFactor="1.0" speedDev="0.1"
           tau="1.0" carFollowModel="Krauss" color="0.8,0.8,0.8"/>
    <!-- A parked car (only ever stands at its parking place). -->
    <vType id="parked" vClass="passenger" length="4.50" width="1.80" minGap="1.00"
           sigma="0" speedDev="0" color="0.3,0.3,0.8"/>
</additional>
