"""The fetch/build study's directions come out of the model, and each emergent one can fail (issue 18): small
studies (2 simulated participants x 3 conditions, lockstep) with the average participant, and with persona
settings under which a direction turns: a participant who writes its manual allocation out in turn without
weighing anything (rescheduling time: manual no slower than semi), and one who notices and keeps everything
(the SA score: no poorer under autonomy). The structural directions hold in all of them."""
from __future__ import annotations

import io

import pytest
from rich.console import Console

from deploy.studies.fetchbuild import DIRECTIONS
from deploy.studies.study import run_study

from .conftest import REPO

NOMINAL = REPO / "deploy" / "fetchbuild-nominal.toml"
ROTATE = {"manual_strategy": '"rotate"', "write_s": "0.5"}
PERFECT_MEMORY = {"memory_decay": "0.0", "recall_threshold": "-10.0", "notice_idle": "1.0", "notice_busy": "1.0",
                  "false_alarm": "0.0"}


def _study(root, name: str, overrides: dict[str, str] | None = None) -> dict:
    """A 2-participant study of the average persona with these persona overrides; its analysis."""
    text = NOMINAL.read_text()
    if overrides:
        inline = ", ".join(f"{k} = {v}" for k, v in overrides.items())
        mine = 'name = "subject"\nkind = "fb-human"\n[peers.params]\npersona = "average"\nbody = "nominal"\n'
        assert mine in text
        text = text.replace(mine, mine + f"overrides = {{ {inline} }}\n")
    (root / f"{name}-team.toml").write_text(text)
    study = root / f"{name}.toml"
    study.write_text(f'study = "fetchbuild"\nteam = "{root / f"{name}-team.toml"}"\nparticipants = 2\n'
                     'personas = ["average"]\n')
    _, summary = run_study(study, participants=None, seed=None, out=root / name, jobs=2,
                           console=Console(file=io.StringIO(), width=120))
    assert not summary["failed"], summary["failed"]
    return summary["analysis"]


@pytest.fixture(scope="module")
def studies(tmp_path_factory):
    root = tmp_path_factory.mktemp("directions")
    return {name: _study(root, name, o) for name, o in
            (("average", None), ("rotate", ROTATE), ("perfect-memory", PERFECT_MEMORY))}


def _holds(analysis: dict) -> dict[str, bool]:
    return {f["finding"]: f["holds"] for f in analysis["findings"]}


def test_every_direction_says_where_it_comes_from(studies):
    a = studies["average"]
    assert [f["measure"] for f in a["findings"]] == [d["measure"] for d in DIRECTIONS]  # every one was checked
    assert {f["origin"] for f in a["findings"]} <= {"emerged", "structural"}  # none is an input any more
    for f in a["findings"]:
        assert f["mechanism"] and f["turns_when"] and f["paper"][:3] in ("001", "003")
        assert set(f["means"]) == {f["lower"], f["higher"]}
    holds = _holds(a)
    assert holds["rescheduling_time: semi < manual"] and holds["rescheduling_time: autonomous < semi"]
    assert holds["sa_fig3: manual < autonomous"]  # what it allocated itself it knows; the rest fades
    assert a["direction_matches_003"] == all(f["holds"] for f in a["findings"] if f["paper"].startswith("003"))
    # assembly time: structural when the robot minimises the makespan, emerged under 003 eq. 12's objective
    origin = {"makespan": "structural", "max_workload": "emerged"}[a["objective"]]
    assert {f["origin"] for f in a["findings"] if f["measure"] == "assembly_time"} == {origin}


def test_a_participant_who_writes_out_its_manual_allocation_in_turn_turns_the_rescheduling_direction(studies):
    a = studies["rotate"]
    holds = _holds(a)
    means = a["rescheduling_time"]["conditions"]
    assert means["manual"]["mean"] < means["semi"]["mean"]  # manual now the quicker of the two
    assert not holds["rescheduling_time: semi < manual"] and a["direction_matches_003"] is False
    assert holds["rescheduling_time: autonomous < semi"]  # structural: it holds whatever the persona


def test_a_participant_who_keeps_everything_it_saw_is_as_aware_under_autonomy(studies):
    a = studies["perfect-memory"]
    holds = _holds(a)
    for sa in ("sa_fig3: manual < autonomous", "sa_q1: semi < autonomous", "sa_q9: manual < autonomous"):
        assert not holds[sa], sa
    assert all(a[m]["conditions"][c]["mean"] == 0 for m in ("sa_fig3", "sa_q1", "sa_q9")
               for c in ("manual", "semi", "autonomous"))
    assert a["direction_matches_001"] is False
    # what it remembers changes no decision (its memory draws from its own stream); the assembly times are not
    # compared: the engine's search stops on a wall-clock limit, so a loaded machine may plan another schedule
    assert a["rescheduling_time"]["conditions"] == studies["average"]["rescheduling_time"]["conditions"]
