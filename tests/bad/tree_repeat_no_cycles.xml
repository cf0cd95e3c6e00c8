<!-- expect: 4:5: <Repeat> needs the port 'num_cycles' (add num_cycles="..."; BT.CPP loads this file; it fails at the first tick) -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <Repeat>
      <GetTasks/>
    </Repeat>
  </BehaviorTree>
</root>
