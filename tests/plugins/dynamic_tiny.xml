<?xml version="1.0" encoding="UTF-8"?>
<!-- tiny.xml in Dynamic Disaster Rescue (the plugin "dynamic"), for the tests: two victims hidden (V1
     at (5, 3), beside T4; V2 at (7, 15)), a collapse from t = 0 across the column x = 3 that T4's
     Manhattan route from the start runs down, executions that fail as often as one in two (capability
     5), three futures for the fitness, and a victim revealed worth half a task. -->
<scenario format="1" name="tiny-dynamic" plugins="dynamic">
  <world width="20" height="20" energy_factor="1">
    <start x="2" y="10"/>
    <obstacle x_min="8" x_max="10" y_min="6" y_max="14"/>
    <victims count="2" seed="1" radius="6" scan="1" scan_energy="5"/>
    <collapse x_min="3" x_max="3" y_min="6" y_max="7" at="0"/>
    <unreliable failure="0.5" reference="5" seed="2"/>
  </world>
  <task_type name="Excavation"     priority="4" time_limit="30" energy_rate="10" workload="10"/>
  <task_type name="Communication"  priority="3" time_limit="30" energy_rate="10" workload="10"/>
  <task_type name="Transportation" priority="2" time_limit="30" energy_rate="10" workload="10"/>
  <task_type name="Search"         priority="1"                 energy_rate="10" workload="10"/>
  <robot_type name="R1" speed="10" energy="500">
    <capability task="Excavation" value="10"/> <capability task="Communication" value="5"/>
    <capability task="Transportation" value="5"/> <capability task="Search" value="5"/>
  </robot_type>
  <robot_type name="R4" speed="10" energy="500">
    <capability task="Excavation" value="5"/> <capability task="Communication" value="5"/>
    <capability task="Transportation" value="5"/> <capability task="Search" value="10"/>
  </robot_type>
  <team>
    <robot id="R1-1" type="R1"/>
    <robot id="R4-1" type="R4"/>
  </team>
  <tasks>
    <task id="T1" type="Excavation"     x="14" y="10"/>
    <task id="T2" type="Search"         x="16" y="16"/>
    <task id="T3" type="Communication"  x="16" y="3"/>
    <task id="T4" type="Transportation" x="3"  y="4"/>
  </tasks>
  <auction order="priority" reply_timeout="1.0"/>
  <evolution grammar="../../grammars/abte_template.bnf" population="20" generations="10" max_depth="7" seed="1"
             futures="3"/>
  <fitness alpha="0.02" beta="0.05" gamma="1" unfinished_penalty="10000">
    <term name="found" weight="-5000"/>
  </fitness>
</scenario>
