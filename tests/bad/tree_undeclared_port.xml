<!-- expect: 4:17: port 'description' is not declared for <MoveToTask> (<MoveToTask> has no ports; editor metadata goes in _-prefixed attributes) -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <MoveToTask description="walk there"/>
  </BehaviorTree>
</root>
