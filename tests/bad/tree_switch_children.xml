<!-- expect: 4:5: <Switch2> has 2 children, needs exactly 3 children (BT.CPP loads this file; it fails at the first tick) -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <Switch2 variable="{mode}" case_1="a" case_2="b">
      <GetTasks/>
      <MoveToTask/>
    </Switch2>
  </BehaviorTree>
</root>
