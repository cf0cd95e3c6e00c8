<!-- expect: 3:17: tree ID 'GetTasks' is also a node ID (BT.CPP cannot tell them apart; rename the tree) -->
<root BTCPP_format="4">
  <BehaviorTree ID="GetTasks">
    <GetTasks/>
  </BehaviorTree>
</root>
