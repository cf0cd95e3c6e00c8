<!-- expect: 20:14: grammar file '/proc/self/environ' is not a regular file (a file of the system's /proc) (name a grammar file (.bnf)) -->
<scenario format="1" name="bad">
  <world width="100" height="100" energy_factor="5">
    <start x="50" y="50"/>
    <obstacle x_min="15" x_max="20" y_min="10" y_max="25"/>
  </world>
  <task_type name="Excavation" priority="4" time_limit="60" energy_rate="100" workload="100"/>
  <task_type name="Search" priority="1" energy_rate="100" workload="100"/>
  <robot_type name="R1" speed="100" energy="20000">
    <capability task="Excavation" value="10"/>
    <capability task="Search" value="5"/>
  </robot_type>
  <team>
    <robot id="R1-1" type="R1"/>
  </team>
  <tasks>
    <task id="T1" type="Excavation" x="86" y="6"/>
    <task id="T2" type="Search" x="40" y="70"/>
  </tasks>
  <evolution grammar="/proc/self/environ"/>
</scenario>
