<!-- expect: 2:1: <root> has no BTCPP_format (add BTCPP_format="4"; files without it are BT.CPP v3) -->
<root main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <GetTasks/>
  </BehaviorTree>
</root>
