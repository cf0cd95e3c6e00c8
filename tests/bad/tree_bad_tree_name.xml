<!-- expect: 3:17: tree ID 'Main Tree' contains forbidden character(s) space -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main Tree">
    <GetTasks/>
  </BehaviorTree>
</root>
