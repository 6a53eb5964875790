"""Personas in launched kitting sessions: what the robot estimates and does for each."""
from __future__ import annotations

import pytest

from agents.kitting.persona import kitting_persona, load_kitting_personas
from deploy.team.paths import KITTING_PERSONAS
from deploy.team.teamfile import load_team, with_choices

from .conftest import DEMO, run_team


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    root = tmp_path_factory.mktemp("personas")
    (root / "team.toml").write_text(DEMO)
    out = {}
    for name in ("lead", "follow", "error-prone"):
        team = with_choices(load_team(root / "team.toml"), persona=name)
        path = root / f"{name}.toml"
        path.write_text(DEMO.replace('persona = "collaborative-follow"', f'persona = "{name}"'))
        assert team.peer("participant").params["persona"] == name
        result = run_team(path, root / name)
        assert result.outcome == "completed", result.reason
        out[name] = result.summary["figures"]
    return out


def test_presets_exist_and_validate():
    presets = load_kitting_personas(KITTING_PERSONAS)
    assert {"lead", "collaborative-lead", "collaborative-follow", "follow"} <= set(presets)
    assert presets["lead"].follow < presets["collaborative-lead"].follow < presets["collaborative-follow"].follow \
        < presets["follow"].follow
    with pytest.raises(ValueError, match="follow must be within"):
        kitting_persona("lead", {"follow": 1.5}, KITTING_PERSONAS)
    with pytest.raises(ValueError, match="unknown persona"):
        kitting_persona("captain", None, KITTING_PERSONAS)


def test_a_leader_is_estimated_leading_and_receives_fewer_assignments(sessions):
    lead, follow = sessions["lead"], sessions["follow"]
    assert lead["mean_following"] < follow["mean_following"] - 0.15
    assert lead["assigned_to_human"] < follow["assigned_to_human"]
    assert lead["assigned_to_robot"] > follow["assigned_to_robot"]


def test_an_error_prone_participant_has_wrong_blocks_returned(sessions):
    sloppy, careful = sessions["error-prone"], sessions["follow"]
    assert sloppy["misplaced"] >= 3
    assert sloppy["returned_by_robot"] >= 1
    # the belief learns error-proneness from the participant's own choices only (000 App. C after eq. 26)
    assert sloppy["mean_error"] > careful["mean_error"] + 0.1 and sloppy["mean_error"] > 3 * careful["mean_error"]
