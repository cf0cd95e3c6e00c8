<!-- expect: 2:1: several <BehaviorTree>s but no main_tree_to_execute (add main_tree_to_execute="A") -->
<root BTCPP_format="4">
  <BehaviorTree ID="A">
    <GetTasks/>
  </BehaviorTree>
  <BehaviorTree ID="B">
    <MoveToTask/>
  </BehaviorTree>
</root>
