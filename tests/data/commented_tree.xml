<?xml version="1.0"?>
<!-- a file header -->
<root BTCPP_format="4" main_tree_to_execute="Main">
  <!-- the main tree -->
  <BehaviorTree ID="Main">
    <!-- first -->
    <Sequence>
      <Script code="x := 1"/> <!-- after the script -->
      <!-- before fallback -->
      <Fallback>
        <AlwaysFailure/>
        <!-- trailing in fallback -->
      </Fallback>
    </Sequence>
  </BehaviorTree>
  <!-- models -->
  <TreeNodesModel>
    <Action ID="Work" editable="true"/>
  </TreeNodesModel>
  <!-- the end -->
</root>
