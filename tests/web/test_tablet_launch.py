"""What the launcher does for a tablet member before anything starts."""
from __future__ import annotations

import pytest

from deploy.run.launcher import LaunchError, Launcher
from deploy.team.teamfile import load_team

from .tablet_session import team_with_tablet


def test_a_tablet_team_on_the_lockstep_clock_is_refused_with_what_to_do(tmp_path):
    text = team_with_tablet("demo.toml").replace('mode = "fast"', 'mode = "lockstep"')
    path = tmp_path / "team.toml"
    path.write_text(text)
    with pytest.raises(LaunchError, match="participant is a tablet.*--clock realtime or --clock fast"):
        Launcher(load_team(path), tmp_path / "run")


def test_bad_tablet_params_name_the_member_and_the_fields(tmp_path):
    from deploy.team.registry import peer_class
    from protocols.session import PeerSettings

    settings = PeerSettings(name="participant", kind="tablet", team="demo", params={"colour": "x"})
    with pytest.raises(ValueError, match=r"participant.*params.* of a tablet are: .*\bhost, port\b.*skill_limit_s"):
        peer_class("tablet")(settings)
