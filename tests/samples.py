"""One sample of every message kind (shared by the codec tests)."""
from __future__ import annotations

from protocols import actions as A
from protocols.messages import (
    AckFinish, AckStart, Belief, Command, Dispatch, EmergencyStop, Fault, Pose, Probe, Rejection, Schedule,
    ScheduledSubtask, Sent, SessionEnd, SkillCancel, SkillReply, SkillRequest, Tick, TickAck, WorldState,
    AllocationChoice, AllocationItem, AllocationRequest, MemberDurations, SagatAnswer, SagatFreeze, SagatRating, SagatResponse,
)
from protocols import events as E
from protocols import view as V
from protocols.subtask import TaskBoard, start

PATTERN = ("pink", "orange", "green", "blue", "green") * 4


def sample_bodies() -> list:
    board = start(TaskBoard.new(PATTERN), A.make_action("H1", 1, color="pink"), 2.5)
    grid = tuple(i / 10 for i in range(11))
    return [
        A.SelectTask(actor="human", subtask=1, color="pink", block="p-03"),
        A.AssignTask(actor="robot", subtask=2, color="orange"),
        A.ReturnBlock(actor="robot", subtask=3, block="g-1"),
        A.PerformAssigned(actor="human", subtask=4, color="blue"),
        A.CancelAssignment(actor="human", subtask=5),
        A.RejectAssignment(actor="robot", subtask=6),
        board,
        Command(member="fetch", action=A.make_action("R1", 1, color="pink")),
        Rejection(of_sender="participant", of_seq=4, of_kind="select_task", reason="spot order"),
        Dispatch(member="pr2", subtask="fetch_A", earliest_start=10.0, latest_start=20.0, expected_finish=35.0),
        AckStart(member="pr2", subtask="fetch_A"),
        AckFinish(member="fetch", subtask=7, ok=False, detail="gripper"),
        Schedule(entries=(ScheduledSubtask(subtask=1, member="fetch", start=0.0, finish=18.0, label="W1-1"),),
                 makespan=18.0, proven_optimal=True, solve_ms=3.2),
        Belief(grid=grid, following=(1 / 11,) * 11, error=(1 / 11,) * 11, mean_following=0.5, mean_error=0.5),
        Tick(tick=3, time=1.5, dt=0.5, mode="lockstep", expect=(Sent("planner", "mixteam/t/board", 9),)),
        TickAck(tick=3, sent=(Sent("planner", "mixteam/t/board", 10),)),
        SessionEnd(reason="done", figures={"makespan": 170.0}, details={"placed_by": {"fetch": 6}}),
        Fault(member="fetch", fault="fail_task", detail="drop the block"),
        EmergencyStop(engaged=True, reason="button"),
        Probe(n=1, action=A.AssignTask(actor="human", subtask=7, color="pink")),
        SkillRequest(member="fetch", skill="pick_and_place", id=7, subtask=3, color="green"),
        SkillCancel(member="fetch", id=7),
        SkillReply(accepted=False, reason="no green block left on the robot's tables"),
        E.SkillDone(t=12.5, member="fetch", skill="pick_and_place", subtask=3, color="green", duration=18.2),
        E.SkillFailed(member="pr2", skill="fetch", reason="station held", subtask="fetch3"),
        E.ZoneViolation(t=3.0, member="fetch", zone="human_area", depth=0.02, part="gripper_link"),
        E.BlockPicked(member="fetch", block="green-r02", color="green", source="near_table"),
        E.BlockPlaced(t=12.4, member="fetch", spot=3, color="green", block="green-r02"),
        E.BlockStored(member="participant", block="pink-h01", color="pink", table="far_table"),
        E.BlockOnConveyor(block="blue-r01", color="blue", spot=7),
        E.BlockDelivered(block="blue-r01", color="blue"),
        E.LightChanged(on=True),
        E.StationEntered(member="robot", station="fetch_station_1"),
        E.StationLeft(member="robot", station="fetch_station_1"),
        E.StationQueued(member="subject", station="fetch_station_1"),
        E.KitFetched(member="robot", kit=3),
        E.KitBuilt(member="subject", kit=3, station="build_station_1"),
        WorldState(poses=(Pose("fetch", 1.0, 2.0, 0.0, 1.57),), light=True),
        V.ViewModel(lab="kitting", bodies=(V.ViewBody("fetch/base_link", "fetch"),),
                    shapes=(V.ViewShape("fetch/base_link", "cylinder", (0.28, 0.2), (0, 0, 0.2, 1, 0, 0, 0), "#9aa3ad"),),
                    robots=(V.ViewRobot("fetch", "fetch", ("base_x",)),),
                    zones=(V.ViewZone("human_area", (-4.5, 0.3, 0.0), (4.5, 4.0, 2.5), "human_area"),)),
        V.ViewFrames(frames=(V.ViewFrame(t=0.2, poses=(V.BodyPose("fetch/base_link", (1, 2, 0, 1, 0, 0, 0)),),
                                         joints=(V.ViewJoints("fetch", (1.0,)),),
                                         zones=(V.ZoneState("human_area", ("fetch:base_link",), True),),
                                         light=True, paths=(V.ViewPath("fetch", ((1, 2, 0), (2, 2, 0))),),
                                         key=True),)),
        AllocationRequest(member="subject", mode="manual", members=("subject", "robot", "assistant"),
                          items=(AllocationItem(subtask="fetch1", kind="fetch",
                                                durations=(MemberDurations("subject", 70.0),
                                                           MemberDurations("robot", 120.0))),)),
        AllocationChoice(member="subject", mode="semi", assignments={"build1": "subject"}, prefers="build",
                         decision_seconds=108.0),
        SagatFreeze(member="subject", at=200.0, members=("subject", "robot", "assistant")),
        SagatAnswer(member="subject", at=200.0,
                    responses=(SagatResponse(question=1, agent="robot", tasks=("fetch2",)),),
                    ratings=(SagatRating(question=2, value=4), SagatRating(question=20, value=1))),
    ]
