<!-- expect: 7:13: node ID 'Move?' contains forbidden character(s) ? -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <GetTasks/>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="Move?"/>
  </TreeNodesModel>
</root>
