<!-- expect: 8:7: <input_port> has no name -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <GetTasks/>
  </BehaviorTree>
  <TreeNodesModel>
    <SubTree ID="Main">
      <input_port default="1"/>
    </SubTree>
  </TreeNodesModel>
</root>
