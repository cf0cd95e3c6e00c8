<?xml version="1.0" encoding="UTF-8"?>
<root BTCPP_format="4" main_tree_to_execute="Greedy">
  <BehaviorTree ID="Greedy">
    <Sequence>
      <CheckState/>
      <GetTasks/>
      <Fallback>
        <MoveToTask/>
        <Sequence>
          <IsBlocked/>
          <AvoidObstacle/>
        </Sequence>
      </Fallback>
      <ReachLocation/>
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
    </Sequence>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="AvoidObstacle">
      <description>Takes the shortest obstacle-free detour to the current task.</description>
    </Action>
    <Action ID="CheckState">
      <description>SUCCESS while the robot's energy is above 10 % of E0.</description>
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
      <description>In a world with claiming: keeps the current task while no one else has executed it, else claims the nearest idle task this robot can execute and afford (Manhattan distance, ties to the first listed); FAILURE when none is left.</description>
    </Action>
    <Action ID="MoveToTask">
      <description>Walks the Manhattan route to the current task; FAILURE where an obstacle blocks it.</description>
    </Action>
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
    <Condition ID="ReachLocation">
      <description>Holds when the robot stands at the current task.</description>
    </Condition>
  </TreeNodesModel>
</root>
