<!-- expect: 4:5: <SubTree ID="Avoid"> names no tree (did you mean Avoidance?) -->
<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <SubTree ID="Avoid"/>
  </BehaviorTree>
  <BehaviorTree ID="Avoidance">
    <AvoidObstacle/>
  </BehaviorTree>
</root>
