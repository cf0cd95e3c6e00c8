<!-- expect: 4:5: <MoveToTask> is a action and cannot have children -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <MoveToTask>
      <IsBlocked/>
    </MoveToTask>
  </BehaviorTree>
</root>
