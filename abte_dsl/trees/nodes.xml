<?xml version="1.0" encoding="UTF-8"?>
<root BTCPP_format="4">
  <TreeNodesModel>
    <Action ID="AllocateTasks">
      <description>Auctioneer: broadcasts the TaskAppointment with the allocation.</description>
    </Action>
    <Action ID="AvoidObstacle">
      <description>Takes the shortest obstacle-free detour to the current task.</description>
    </Action>
    <Action ID="CalculateBid">
      <description>Auctioneer: runs the SSI auction on the reported states.</description>
    </Action>
    <Action ID="CheckState">
      <description>SUCCESS while the robot's energy is above 10 % of E0.</description>
    </Action>
    <Action ID="ConfirmAllocation">
      <description>Auctioneer: RUNNING until every bidder acknowledged the TaskAppointment, which it retransmits to the others; SUCCESS at the deadline.</description>
    </Action>
    <Action ID="EvolveBehaviors">
      <description>Bidder: evolves the execution subtree for its allocated tasks.</description>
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
    <Action ID="Notify">
      <description>Auctioneer: broadcasts the TaskInstruction with the tasks and the reply deadline.</description>
    </Action>
    <Action ID="ReceiveInformation">
      <description>Auctioneer: RUNNING until every bidder's CapabilityInstruction arrived or the deadline passed.</description>
    </Action>
    <Action ID="ReceiveNotification">
      <description>Bidder: RUNNING until a TaskInstruction arrives.</description>
    </Action>
    <Action ID="SendInformation">
      <description>Bidder: replies with a CapabilityInstruction carrying its state.</description>
    </Action>
    <Action ID="WaitAllocation">
      <description>Bidder: RUNNING until the TaskAppointment arrives, then acknowledges it.</description>
    </Action>
    <Condition ID="CallService">
      <description>Holds when this robot has received the task list, which makes it the auctioneer.</description>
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
    <Condition ID="ReachLocation">
      <description>Holds when the robot stands at the current task.</description>
    </Condition>
  </TreeNodesModel>
</root>
