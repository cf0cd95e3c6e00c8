<!-- expect: 4:5: <SubTree ID="Work"> does not remap 'target' (the model of 'Work' declares the port without a default; add target="...") -->
<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <SubTree ID="Work" speed="{fast}"/>
  </BehaviorTree>
  <BehaviorTree ID="Work">
    <GetTasks/>
  </BehaviorTree>
  <TreeNodesModel>
    <SubTree ID="Work">
      <input_port name="target"/>
      <input_port name="speed" default="1"/>
    </SubTree>
  </TreeNodesModel>
</root>
