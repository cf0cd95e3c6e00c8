<!-- expect: 3:3: <BehaviorTree> has no ID (BT.CPP names a <BehaviorTree> only when it is the one element under <root>) -->
<root BTCPP_format="4">
  <BehaviorTree>
    <GetTasks/>
  </BehaviorTree>
  <TreeNodesModel/>
</root>
