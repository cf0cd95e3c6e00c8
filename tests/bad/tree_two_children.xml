<!-- expect: 3:3: <BehaviorTree ID="Main"> has 2 children (a BehaviorTree has exactly one child; wrap several in a <Sequence>) -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <GetTasks/>
    <MoveToTask/>
  </BehaviorTree>
</root>
