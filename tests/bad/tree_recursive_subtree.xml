<!-- expect: 10:5: recursive SubTree: A -> B -> A (a tree may not contain itself) -->
<root BTCPP_format="4" main_tree_to_execute="A">
  <BehaviorTree ID="A">
    <Sequence>
      <GetTasks/>
      <SubTree ID="B"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="B">
    <SubTree ID="A"/>
  </BehaviorTree>
</root>
