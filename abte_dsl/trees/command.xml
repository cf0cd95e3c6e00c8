<?xml version="1.0" encoding="UTF-8"?>
<root BTCPP_format="4" main_tree_to_execute="Command">
  <BehaviorTree ID="Command">
    <Parallel name="Handshake" failure_count="1" success_count="-1">
      <Fallback name="Auctioneer">
        <Inverter>
          <CallService/>
        </Inverter>
        <Sequence>
          <Notify/>
          <ReceiveInformation/>
          <CalculateBid/>
          <AllocateTasks/>
          <ConfirmAllocation/>
        </Sequence>
      </Fallback>
      <Sequence name="Bidder">
        <ReceiveNotification/>
        <SendInformation/>
        <WaitAllocation/>
        <EvolveBehaviors/>
        <SubTree ID="ExecutionBehaviors"/>
      </Sequence>
    </Parallel>
  </BehaviorTree>
  <BehaviorTree ID="ExecutionBehaviors">
    <AlwaysSuccess name="EmptySlot"/>
  </BehaviorTree>
  <TreeNodesModel>
    <Action ID="AllocateTasks">
      <description>Auctioneer: broadcasts the TaskAppointment with the allocation.</description>
    </Action>
    <Action ID="CalculateBid">
      <description>Auctioneer: runs the SSI auction on the reported states.</description>
    </Action>
    <Action ID="ConfirmAllocation">
      <description>Auctioneer: RUNNING until every bidder acknowledged the TaskAppointment, which it retransmits to the others; SUCCESS at the deadline.</description>
    </Action>
    <Action ID="EvolveBehaviors">
      <description>Bidder: evolves the execution subtree for its allocated tasks.</description>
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
  </TreeNodesModel>
</root>
