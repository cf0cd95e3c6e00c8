<!-- expect: 4:13: <Script> code: script error at column 6: unexpected ':=' (BT.CPP refuses the tree at load; see docs/interop.md for the scripting language) -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <Script code="x := := 3"/>
  </BehaviorTree>
</root>
