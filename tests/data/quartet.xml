<?xml version="1.0" encoding="UTF-8"?>
<!-- tiny.xml's world with four robots and eight tasks: a team in which, when the auctioneer R1-1 dies,
     the next robot (R2-1) takes over and two more bid (tests/test_team.py). -->
<scenario format="1" name="quartet">
  <world width="20" height="20" energy_factor="1">
    <start x="2" y="10"/>
    <obstacle x_min="8" x_max="10" y_min="6" y_max="14"/>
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
    <robot id="R2-1" type="R4" x="18" y="2"/>
    <robot id="R3-1" type="R1" x="2" y="18"/>
    <robot id="R4-1" type="R4" x="18" y="18"/>
  </team>
  <tasks>
    <task id="T1" type="Excavation"     x="14" y="10"/>
    <task id="T2" type="Search"         x="16" y="16"/>
    <task id="T3" type="Communication"  x="16" y="3"/>
    <task id="T4" type="Transportation" x="3"  y="4"/>
    <task id="T5" type="Excavation"     x="4"  y="16"/>
    <task id="T6" type="Search"         x="12" y="18"/>
    <task id="T7" type="Communication"  x="19" y="9"/>
    <task id="T8" type="Transportation" x="6"  y="2"/>
  </tasks>
  <auction order="priority" reply_timeout="1.0"/>
  <evolution grammar="../../grammars/abte_template.bnf" population="20" generations="10" max_depth="7" seed="1"/>
  <fitness alpha="0.02" beta="0.05" gamma="1" unfinished_penalty="10000"/>
</scenario>
