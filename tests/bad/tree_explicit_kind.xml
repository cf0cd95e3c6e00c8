<!-- expect: 4:5: <IsBlocked> is a Condition, not an Action -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <Action ID="IsBlocked"/>
  </BehaviorTree>
</root>
