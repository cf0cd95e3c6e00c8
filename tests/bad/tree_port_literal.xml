<!-- expect: 4:13: <Repeat> num_cycles="lots" is not a valid int (BT.CPP refuses it at load: can't convert string [lots] to integer) -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <Repeat num_cycles="lots">
      <GetTasks/>
    </Repeat>
  </BehaviorTree>
</root>
