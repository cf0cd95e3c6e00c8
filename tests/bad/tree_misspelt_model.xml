<!-- expect: 6:3: <TreeNodeModel> cannot stand directly under <root> (did you mean <TreeNodesModel>?; BT.CPP ignores it) -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <GetTasks/>
  </BehaviorTree>
  <TreeNodeModel>
    <Action ID="Extra"/>
  </TreeNodeModel>
</root>
