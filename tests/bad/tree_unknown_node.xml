<!-- expect: 6:7: unknown node <MoveTo> (did you mean <MoveToTask>?) -->
<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence>
      <GetTasks/>
      <MoveTo/>
    </Sequence>
  </BehaviorTree>
</root>
