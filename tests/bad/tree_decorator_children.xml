<!-- expect: 4:5: <Inverter> has 2 children, needs exactly 1 child (a decorator wraps exactly one node) -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <Inverter>
      <IsBlocked/>
      <IsSearch/>
    </Inverter>
  </BehaviorTree>
</root>
