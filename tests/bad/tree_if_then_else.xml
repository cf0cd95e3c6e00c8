<!-- expect: 4:5: <IfThenElse> has 1 child, needs 2 to 3 children (BT.CPP loads this file; it fails at the first tick) -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <IfThenElse>
      <IsBlocked/>
    </IfThenElse>
  </BehaviorTree>
</root>
