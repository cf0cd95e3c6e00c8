<?xml version="1.0" encoding="UTF-8"?>
<!-- The authors' fixed 120-task list (reference/abte_tasks_120.csv, in that order); the option "tasks N" takes its first N rows. -->
<scenario format="1" name="paper-tasks">
  <world width="100" height="100" energy_factor="5">
    <start x="50" y="50"/>
    <obstacle x_min="15" x_max="20" y_min="10" y_max="25"/>
    <obstacle x_min="50" x_max="62" y_min="60" y_max="75"/>
    <obstacle x_min="40" x_max="58" y_min="42" y_max="48"/>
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
  <tasks>
    <task id="T1" type="Communication" x="86" y="6"/>
    <task id="T2" type="Transportation" x="96" y="96"/>
    <task id="T3" type="Excavation" x="0" y="50"/>
    <task id="T4" type="Search" x="63" y="34"/>
    <task id="T5" type="Excavation" x="70" y="33"/>
    <task id="T6" type="Communication" x="84" y="14"/>
    <task id="T7" type="Search" x="41" y="6"/>
    <task id="T8" type="Transportation" x="72" y="34"/>
    <task id="T9" type="Transportation" x="10" y="13"/>
    <task id="T10" type="Communication" x="52" y="55"/>
    <task id="T11" type="Excavation" x="4" y="23"/>
    <task id="T12" type="Search" x="68" y="100"/>
    <task id="T13" type="Search" x="42" y="50"/>
    <task id="T14" type="Transportation" x="95" y="42"/>
    <task id="T15" type="Excavation" x="91" y="53"/>
    <task id="T16" type="Communication" x="67" y="58"/>
    <task id="T17" type="Communication" x="21" y="81"/>
    <task id="T18" type="Excavation" x="96" y="0"/>
    <task id="T19" type="Search" x="68" y="52"/>
    <task id="T20" type="Transportation" x="38" y="20"/>
    <task id="T21" type="Excavation" x="84" y="51"/>
    <task id="T22" type="Transportation" x="88" y="11"/>
    <task id="T23" type="Search" x="19" y="86"/>
    <task id="T24" type="Communication" x="80" y="66"/>
    <task id="T25" type="Transportation" x="47" y="21"/>
    <task id="T26" type="Search" x="30" y="99"/>
    <task id="T27" type="Communication" x="5" y="71"/>
    <task id="T28" type="Excavation" x="73" y="16"/>
    <task id="T29" type="Search" x="99" y="20"/>
    <task id="T30" type="Communication" x="46" y="27"/>
    <task id="T31" type="Transportation" x="1" y="65"/>
    <task id="T32" type="Excavation" x="86" y="70"/>
    <task id="T33" type="Transportation" x="35" y="75"/>
    <task id="T34" type="Search" x="51" y="51"/>
    <task id="T35" type="Excavation" x="89" y="25"/>
    <task id="T36" type="Communication" x="73" y="41"/>
    <task id="T37" type="Communication" x="55" y="0"/>
    <task id="T38" type="Transportation" x="39" y="90"/>
    <task id="T39" type="Excavation" x="87" y="46"/>
    <task id="T40" type="Search" x="65" y="0"/>
    <task id="T41" type="Excavation" x="93" y="16"/>
    <task id="T42" type="Communication" x="71" y="38"/>
    <task id="T43" type="Search" x="13" y="90"/>
    <task id="T44" type="Transportation" x="42" y="15"/>
    <task id="T45" type="Excavation" x="37" y="20"/>
    <task id="T46" type="Communication" x="100" y="12"/>
    <task id="T47" type="Transportation" x="47" y="25"/>
    <task id="T48" type="Search" x="94" y="47"/>
    <task id="T49" type="Communication" x="5" y="91"/>
    <task id="T50" type="Excavation" x="84" y="52"/>
    <task id="T51" type="Search" x="43" y="41"/>
    <task id="T52" type="Transportation" x="71" y="78"/>
    <task id="T53" type="Search" x="71" y="3"/>
    <task id="T54" type="Communication" x="34" y="78"/>
    <task id="T55" type="Excavation" x="85" y="32"/>
    <task id="T56" type="Transportation" x="60" y="95"/>
    <task id="T57" type="Communication" x="38" y="43"/>
    <task id="T58" type="Search" x="50" y="77"/>
    <task id="T59" type="Transportation" x="89" y="69"/>
    <task id="T60" type="Excavation" x="17" y="86"/>
    <task id="T61" type="Transportation" x="8" y="56"/>
    <task id="T62" type="Communication" x="4" y="92"/>
    <task id="T63" type="Search" x="91" y="91"/>
    <task id="T64" type="Excavation" x="91" y="44"/>
    <task id="T65" type="Search" x="91" y="84"/>
    <task id="T66" type="Communication" x="84" y="72"/>
    <task id="T67" type="Excavation" x="67" y="61"/>
    <task id="T68" type="Transportation" x="35" y="55"/>
    <task id="T69" type="Search" x="92" y="21"/>
    <task id="T70" type="Transportation" x="73" y="58"/>
    <task id="T71" type="Excavation" x="71" y="56"/>
    <task id="T72" type="Communication" x="67" y="82"/>
    <task id="T73" type="Excavation" x="66" y="87"/>
    <task id="T74" type="Communication" x="43" y="80"/>
    <task id="T75" type="Search" x="74" y="71"/>
    <task id="T76" type="Transportation" x="23" y="65"/>
    <task id="T77" type="Transportation" x="4" y="63"/>
    <task id="T78" type="Search" x="72" y="86"/>
    <task id="T79" type="Communication" x="69" y="48"/>
    <task id="T80" type="Excavation" x="33" y="93"/>
    <task id="T81" type="Transportation" x="76" y="70"/>
    <task id="T82" type="Excavation" x="50" y="93"/>
    <task id="T83" type="Communication" x="60" y="51"/>
    <task id="T84" type="Search" x="76" y="66"/>
    <task id="T85" type="Search" x="28" y="95"/>
    <task id="T86" type="Excavation" x="71" y="85"/>
    <task id="T87" type="Transportation" x="90" y="99"/>
    <task id="T88" type="Communication" x="59" y="35"/>
    <task id="T89" type="Transportation" x="34" y="71"/>
    <task id="T90" type="Search" x="96" y="2"/>
    <task id="T91" type="Excavation" x="17" y="42"/>
    <task id="T92" type="Communication" x="79" y="65"/>
    <task id="T93" type="Communication" x="33" y="47"/>
    <task id="T94" type="Transportation" x="45" y="50"/>
    <task id="T95" type="Search" x="23" y="46"/>
    <task id="T96" type="Excavation" x="52" y="21"/>
    <task id="T97" type="Excavation" x="0" y="99"/>
    <task id="T98" type="Transportation" x="15" y="2"/>
    <task id="T99" type="Communication" x="27" y="15"/>
    <task id="T100" type="Search" x="5" y="24"/>
    <task id="T101" type="Search" x="50" y="97"/>
    <task id="T102" type="Communication" x="49" y="93"/>
    <task id="T103" type="Transportation" x="99" y="100"/>
    <task id="T104" type="Excavation" x="35" y="16"/>
    <task id="T105" type="Excavation" x="86" y="10"/>
    <task id="T106" type="Search" x="73" y="86"/>
    <task id="T107" type="Communication" x="56" y="38"/>
    <task id="T108" type="Transportation" x="14" y="10"/>
    <task id="T109" type="Transportation" x="14" y="33"/>
    <task id="T110" type="Communication" x="23" y="35"/>
    <task id="T111" type="Search" x="52" y="100"/>
    <task id="T112" type="Excavation" x="18" y="84"/>
    <task id="T113" type="Communication" x="79" y="2"/>
    <task id="T114" type="Excavation" x="2" y="13"/>
    <task id="T115" type="Transportation" x="6" y="54"/>
    <task id="T116" type="Search" x="10" y="98"/>
    <task id="T117" type="Search" x="65" y="52"/>
    <task id="T118" type="Transportation" x="99" y="35"/>
    <task id="T119" type="Communication" x="35" y="61"/>
    <task id="T120" type="Excavation" x="56" y="80"/>
  </tasks>
  <auction order="priority" reply_timeout="1.0"/>
  <!-- The GE searches the paper's grammar (Eq. 5-13). grammars/abte_template.bnf, the family of trees
       around the fixed tree that produced the published figures (reference/README.md), gives the same
       figures: "abte experiment" with that grammar (docs/experiments.md). -->
  <evolution grammar="../grammars/disaster_rescue.bnf" population="100" generations="100"
             max_depth="7" crossover="variable_onepoint" crossover_probability="0.75"
             mutation_probability="0.01" tournament_size="2" elite="1" seed="1"/>
  <fitness alpha="0.02" beta="0.05" gamma="1" unfinished_penalty="10000"/>
  <simulation max_ticks="200" max_root_failures="50" stop_energy="0.10"/>
</scenario>
