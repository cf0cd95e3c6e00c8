<?xml version="1.0" encoding="UTF-8"?>
<!-- The best tree we wrote by hand for Dynamic Disaster Rescue (docs/world.md), from the leaves of
     grammars/dynamic_rescue.bnf and BT.CPP's built-ins: charge when the battery is below half; else take
     the next task, go there (around what blocks the way), sense for victims there, and execute the task,
     trying up to three times. The method expert runs it in every robot, in the GE's place. -->
<root BTCPP_format="4" main_tree_to_execute="Expert">
  <BehaviorTree ID="Expert">
    <Fallback>
      <Sequence>
        <BatteryLow/>
        <Charge/>
      </Sequence>
      <Sequence>
        <GetTasks/>
        <Fallback>
          <MoveToTask/>
          <Sequence>
            <IsBlocked/>
            <AvoidObstacle/>
          </Sequence>
        </Fallback>
        <ForceSuccess>
          <Scan/>
        </ForceSuccess>
        <RetryUntilSuccessful num_attempts="3">
          <Fallback>
            <Sequence>
              <IsExcavation/>
              <ExecuteExcavation/>
            </Sequence>
            <Sequence>
              <IsCommunication/>
              <ExecuteCommunication/>
            </Sequence>
            <Sequence>
              <IsTransportation/>
              <ExecuteTransportation/>
            </Sequence>
            <Sequence>
              <IsSearch/>
              <ExecuteSearch/>
            </Sequence>
          </Fallback>
        </RetryUntilSuccessful>
      </Sequence>
    </Fallback>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="AvoidObstacle">
      <description>Takes the shortest obstacle-free detour to the current task.</description>
    </Action>
    <Action ID="Charge">
      <description>Walks to the nearest charging station and charges to full there (plugin charging).</description>
    </Action>
    <Action ID="ExecuteCommunication">
      <description>Performs the current task if it is a Communication task.</description>
    </Action>
    <Action ID="ExecuteExcavation">
      <description>Performs the current task if it is an Excavation task.</description>
    </Action>
    <Action ID="ExecuteSearch">
      <description>Performs the current task if it is a Search task.</description>
    </Action>
    <Action ID="ExecuteTransportation">
      <description>Performs the current task if it is a Transportation task.</description>
    </Action>
    <Action ID="GetTasks">
      <description>Selects the next allocated unfinished task as the current task; FAILURE when none is left.</description>
    </Action>
    <Action ID="MoveToTask">
      <description>Walks the Manhattan route to the current task; FAILURE where an obstacle blocks it.</description>
    </Action>
    <Action ID="Scan">
      <description>Senses hidden victims within the radius; SUCCESS if it revealed one (plugin dynamic).</description>
    </Action>
    <Condition ID="BatteryLow">
      <input_port name="below" type="double" default="0.5">a share of E0</input_port>
      <description>Holds while the robot's energy is below `below` of E0 (plugin charging).</description>
    </Condition>
    <Condition ID="IsBlocked">
      <description>Holds when the last move stopped at an obstacle.</description>
    </Condition>
    <Condition ID="IsCommunication">
      <description>Holds when the current task is a Communication task.</description>
    </Condition>
    <Condition ID="IsExcavation">
      <description>Holds when the current task is an Excavation task.</description>
    </Condition>
    <Condition ID="IsSearch">
      <description>Holds when the current task is a Search task.</description>
    </Condition>
    <Condition ID="IsTransportation">
      <description>Holds when the current task is a Transportation task.</description>
    </Condition>
  </TreeNodesModel>
</root>
