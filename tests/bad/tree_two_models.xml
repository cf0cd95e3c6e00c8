<!-- expect: 7:3: a second <TreeNodesModel> (BT.CPP reads only one; merge their models into the first) -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <GetTasks/>
  </BehaviorTree>
  <TreeNodesModel/>
  <TreeNodesModel/>
</root>
