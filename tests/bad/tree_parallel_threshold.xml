<!-- expect: 4:5: <Parallel> success_count=3 cannot be met with 2 children (negative counts are taken from the child total: -1 means all; BT.CPP loads this file; it fails at the first tick) -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <Parallel success_count="3" failure_count="1">
      <GetTasks/>
      <MoveToTask/>
    </Parallel>
  </BehaviorTree>
</root>
