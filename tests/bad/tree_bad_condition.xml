<!-- expect: 4:15: _skipIf: script error at column 3: unexpected end of script (BT.CPP refuses the tree at load; see docs/interop.md for the scripting language) -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <GetTasks _skipIf="(("/>
  </BehaviorTree>
</root>
