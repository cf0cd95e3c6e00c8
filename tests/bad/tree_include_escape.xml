<!-- expect: 3:12: include '../../../etc/passwd.xml' leaves the folder -->
<root BTCPP_format="4">
  <include path="../../../etc/passwd.xml"/>
  <BehaviorTree ID="Main">
    <GetTasks/>
  </BehaviorTree>
</root>
