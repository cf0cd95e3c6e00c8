<!-- expect: 4:5: <SequenceStar> is a BT.CPP v3 name (use <SequenceWithMemory> in v4) -->
<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <SequenceStar>
      <GetTasks/>
    </SequenceStar>
  </BehaviorTree>
</root>
