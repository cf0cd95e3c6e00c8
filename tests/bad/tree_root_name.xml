<!-- expect: 3:17: tree ID may not be 'Root' ('Root' is reserved by BT.CPP) -->
<root BTCPP_format="4">
  <BehaviorTree ID="Root">
    <GetTasks/>
  </BehaviorTree>
</root>
