<!-- expect: 3:12: included file 'missing.xml' does not exist -->
<root BTCPP_format="4">
  <include path="missing.xml"/>
  <BehaviorTree ID="Main">
    <GetTasks/>
  </BehaviorTree>
</root>
