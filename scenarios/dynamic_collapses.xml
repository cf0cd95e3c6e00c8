<?xml version="1.0" encoding="UTF-8"?>
<!-- Dynamic Disaster Rescue (dynamic_rescue.xml, docs/world.md) with 12 collapses instead of 4: its one change. -->
<scenario format="1" name="dynamic-collapses" plugins="dynamic charging">
  <world width="100" height="100" energy_factor="5">
    <start x="50" y="50"/>
    <obstacle x_min="15" x_max="20" y_min="10" y_max="25"/>
    <obstacle x_min="50" x_max="62" y_min="60" y_max="75"/>
    <obstacle x_min="40" x_max="58" y_min="42" y_max="48"/>
    <victims count="12" seed="3" radius="15" scan="1" scan_energy="100"/>
    <collapses count="12" seed="5" start="5" end="40" size="6"/>
    <unreliable failure="0.3" reference="5" seed="7"/>
    <charger x="25" y="25" rate="1000"/>
    <charger x="75" y="25" rate="1000"/>
    <charger x="25" y="75" rate="1000"/>
    <charger x="75" y="75" rate="1000"/>
  </world>
  <task_type name="Excavation"     priority="4" time_limit="60" energy_rate="100" workload="100"/>
  <task_type name="Communication"  priority="3" time_limit="60" energy_rate="100" workload="100"/>
  <task_type name="Transportation" priority="2" time_limit="60" energy_rate="100" workload="100"/>
  <task_type name="Search"         priority="1"                 energy_rate="100" workload="100"/>
  <robot_type name="R1" speed="100" energy="20000">
    <capability task="Excavation" value="10"/> <capability task="Communication" value="5"/> <capability task="Transportation" value="5"/> <capability task="Search" value="5"/>
  </robot_type>
  <robot_type name="R2" speed="100" energy="20000">
    <capability task="Excavation" value="5"/> <capability task="Communication" value="10"/> <capability task="Transportation" value="5"/> <capability task="Search" value="5"/>
  </robot_type>
  <robot_type name="R3" speed="100" energy="20000">
    <capability task="Excavation" value="5"/> <capability task="Communication" value="5"/> <capability task="Transportation" value="10"/> <capability task="Search" value="5"/>
  </robot_type>
  <robot_type name="R4" speed="100" energy="20000">
    <capability task="Excavation" value="5"/> <capability task="Communication" value="5"/> <capability task="Transportation" value="5"/> <capability task="Search" value="10"/>
  </robot_type>
  <team groups="3"/>
  <tasks generate="60" seed="7"/>
  <auction order="priority" reply_timeout="1.0"/>
  <evolution grammar="../grammars/dynamic_rescue.bnf" population="100" generations="100"
             max_depth="7" crossover="variable_onepoint" crossover_probability="0.75"
             mutation_probability="0.01" tournament_size="2" elite="1" seed="1" futures="5"/>
  <fitness alpha="0.02" beta="0.05" gamma="1" unfinished_penalty="10000">
    <term name="found" weight="-5000"/>
  </fitness>
  <simulation max_ticks="200" max_root_failures="50" stop_energy="0"/>
</scenario>
