<!-- expect: 4:13: port 'num_cycle' is not declared for <Repeat> (did you mean num_cycles?; editor metadata goes in _-prefixed attributes) -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <Repeat num_cycle="3">
      <GetTasks/>
    </Repeat>
  </BehaviorTree>
</root>
