"""The mixteam command: help, team-file errors, schema, replay."""
from __future__ import annotations

import json
import subprocess
import sys
import time

from protocols import codec
from protocols.session import ZenohSettings, free_endpoint, open_session

from .conftest import DEMO, REPO, messages, run_team

MIXTEAM = [sys.executable, "-m", "deploy.cli"]


def mixteam(*args, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(MIXTEAM + list(args), cwd=REPO, capture_output=True, text=True, timeout=120, **kw)


def test_help_explains_every_command():
    out = mixteam("--help").stdout
    for cmd in ("run", "replay", "protocol", "bench"):
        assert cmd in out
    run_help = mixteam("run", "--help").stdout
    for opt in ("--seed", "--clock", "--speed", "--out", "--max-time"):
        assert opt in run_help


def test_team_file_errors_name_file_line_and_expectation(write_team):
    bad = write_team(DEMO.replace('mode = "lockstep"', 'mode = "lockstep"\ntick_rate = 3'))
    line = next(i for i, l in enumerate(bad.read_text().splitlines(), 1) if l.startswith("tick_rate"))
    r = mixteam("run", str(bad))
    assert r.returncode != 0
    assert f"{bad}:{line}: unknown key 'tick_rate'; expected one of: mode, dt, speed, max_time" in r.stderr

    missing = write_team(DEMO.replace('kind = "fetch"', ''), "missing.toml")
    r = mixteam("run", str(missing))
    header = [i for i, l in enumerate(missing.read_text().splitlines(), 1) if l.strip() == "[[peers]]"][2]
    assert r.returncode != 0 and f"{missing}:{header}: missing required key 'kind'" in r.stderr

    unknown_kind = write_team(DEMO.replace('kind = "fetch"', 'kind = "hovercraft"'), "kind.toml")
    r = mixteam("run", str(unknown_kind))
    assert r.returncode != 0 and "unknown peer kind 'hovercraft'" in r.stderr


def test_protocol_schema_covers_every_kind(tmp_path):
    r = mixteam("protocol", "schema", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    schema = json.loads((tmp_path / "messages.schema.json").read_text())
    text = json.dumps(schema)
    from protocols.messages import KINDS
    for kind in KINDS:
        assert f'"{kind}"' in text
    doc = (tmp_path / "PROTOCOL.md").read_text()
    assert "`action/<member>`" in doc and "| H6 |" in doc and "| R6 |" in doc


def test_checked_in_protocol_document_is_current(tmp_path):
    from protocols.schema import protocol_markdown
    assert (REPO / "protocols" / "schema" / "PROTOCOL.md").read_text() == protocol_markdown()


def test_fast_clock_and_replay(tmp_path, write_team):
    team = write_team(DEMO.replace('mode = "lockstep"', 'mode = "fast"\nspeed = 50.0'))
    out = tmp_path / "run"
    result = run_team(team, out)
    assert result.outcome == "completed", result.reason
    assert result.summary["clock"]["mode"] == "fast"  # its speed is `mixteam bench session`'s figure
    recorded = [r for r in messages(out, "seq >= 0 AND kind != 'tick'")]

    r = mixteam("report", str(out))
    assert r.returncode == 0, r.stderr
    for name in ("gantt.png", "belief.png", "board.png", "report.html"):
        assert (out / name).stat().st_size > 1000
    assert "gantt.png" in (out / "report.html").read_text()

    endpoint = free_endpoint()
    got = []
    with open_session(ZenohSettings(mode="peer", listen=(endpoint,))) as s:
        sub = s.declare_subscriber("mixteam/demo/**", lambda smp: got.append(codec.decode(smp.payload.to_bytes())))
        proc = subprocess.Popen(MIXTEAM + ["replay", str(out), "--speed", "0", "--connect", endpoint], cwd=REPO,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        stdout, stderr = proc.communicate(timeout=120)
        time.sleep(0.5)
        sub.undeclare()
    assert proc.returncode == 0, stderr
    replayed = [(e.time, e.sender, e.seq, e.kind) for e in got if not isinstance(e, codec.DecodeError) and e.kind != "tick"]
    # replay publishes as soon as the first link is up; allow the very first messages to race it
    assert len(replayed) >= 0.95 * len(recorded)
    assert set(replayed) <= {(r[0], r[1], r[2], r[3]) for r in recorded}
    assert "replayed" in stdout


def test_replay_of_missing_folder(tmp_path):
    r = mixteam("replay", str(tmp_path))
    assert r.returncode != 0 and "session.sqlite not found" in r.stderr
