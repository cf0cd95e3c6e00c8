<!-- expect: 5:18: malformed XML: Opening and ending tag mismatch: Sequence line 4 and BehaviorTree -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <Sequence>
  </BehaviorTree>
</root>
