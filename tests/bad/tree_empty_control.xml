<!-- expect: 5:7: <Fallback> has 0 children, needs at least 1 child -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <Sequence>
      <Fallback/>
    </Sequence>
  </BehaviorTree>
</root>
