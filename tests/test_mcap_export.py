"""The MCAP export of a real kitting session in physics (deploy/record/mcap_export.py): every channel read back
with its own schema (protobuf through mcap_protobuf, JSON validated against its JSON Schema), the robot's base
link in ``/tf`` where the recording has it at the same simulated time, the scene and the log complete, and the
run report linking the file."""
from __future__ import annotations

import json
import sqlite3

import jsonschema
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from deploy.record.mcap_export import NOISE_KINDS, export_mcap
from deploy.reports.run import make_run_report
from deploy.studies.report import make_report
from deploy.web.view3d.timeline import Timeline
from tests.conftest import REPO, run_team

TOPICS = {"/tf", "/scene", "/log", "/schedule", "/board", "/belief", "/joints", "/light"}
BASE = "fetch/base_link"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("mcap") / "kitting"
    result = run_team(REPO / "deploy" / "kitting.toml", out)
    assert result.outcome == "completed", result.reason
    return out


@pytest.fixture(scope="module")
def exported(run):
    """The export, read back: topic -> [(log_time ns, decoded message)], every message decoded by its schema."""
    res = export_mcap(run)
    protobuf = DecoderFactory()
    read: dict[str, list] = {}
    with open(res.path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=True):
            if channel.message_encoding == "protobuf":
                assert schema.encoding == "protobuf"
                msg = protobuf.decoder_for(channel.message_encoding, schema)(message.data)
            else:
                assert (channel.message_encoding, schema.encoding) == ("json", "jsonschema")
                msg = json.loads(message.data)
                jsonschema.validate(msg, json.loads(schema.data))
            read.setdefault(channel.topic, []).append((message.log_time, msg))
    return res, read


def test_every_channel_decodes_with_its_schema_and_has_messages(exported):
    res, read = exported
    assert set(read) == TOPICS
    assert {t: len(m) for t, m in read.items()} == res.messages
    assert all(read[t] for t in TOPICS)
    assert read["/board"][-1][1]["kind"] == "task_board" and read["/schedule"][0][1]["entries"]
    assert {m["robot"] for _, m in read["/joints"]} == {"fetch"}
    assert len(read["/joints"][0][1]["joints"]) == len(read["/joints"][0][1]["values"]) > 0


def _base_at(read, t: float):
    """The last FrameTransform of the base link logged at or before ``t`` (what Foxglove shows at ``t``)."""
    found = None
    for log_time, msg in read["/tf"]:
        if log_time > round(t * 1e9):
            break
        for tr in msg.transforms:
            if tr.child_frame_id == BASE:
                assert tr.parent_frame_id == "world"
                assert tr.timestamp.seconds * 10**9 + tr.timestamp.nanos == log_time
                found = tr
    return found


def test_the_robot_is_where_the_recording_has_it(run, exported):
    _, read = exported
    tl = Timeline.from_recording(run)
    moves = [f.t for f in tl.frames if not f.key and any(p.name == BASE for p in f.poses)]
    assert len(moves) > 20  # the Fetch drove about: the check compares poses that change
    times = [moves[i * (len(moves) - 1) // 6] + dt for i in range(7) for dt in (0.0, 0.1)]
    expected = {t: tl.state_at(t)[BASE] for t in times}
    assert len(set(expected.values())) > 3
    for t in times:
        tr = _base_at(read, t)
        got = (tr.translation.x, tr.translation.y, tr.translation.z,
               tr.rotation.w, tr.rotation.x, tr.rotation.y, tr.rotation.z)
        assert got == pytest.approx(expected[t], abs=1e-4), t


def test_the_scene_draws_every_body_zone_and_member(run, exported):
    _, read = exported
    tl = Timeline.from_recording(run)
    first = read["/scene"][0][1].entities
    bodies = {e.frame_id for e in first if e.id.startswith("body:")}
    assert bodies == {s.body for s in tl.model.shapes}
    assert all(e.frame_locked for e in first)
    capsules = sum(s.kind == "capsule" for s in tl.model.shapes)
    assert sum(len(e.cylinders) for e in first) == capsules + sum(s.kind == "cylinder" for s in tl.model.shapes)
    assert {e.texts[0].text for e in first if e.id.startswith("label:")} == {"fetch", "participant"}
    zones = [e for _, m in read["/scene"] for e in m.entities if e.id.startswith("zone:")]
    assert {e.id for e in zones} == {f"zone:{z.name}" for z in tl.model.zones}
    assert all(e.cubes[0].color.a < 1 for e in zones)


def test_the_log_holds_every_message_but_the_tick_noise(run, exported):
    _, read = exported
    con = sqlite3.connect(run / "session.sqlite")
    marks = ",".join("?" * len(NOISE_KINDS))
    rows = con.execute(f"SELECT time, sender, kind FROM messages WHERE kind NOT IN ({marks}) ORDER BY time, id",
                       NOISE_KINDS).fetchall()
    con.close()
    logged = [(t, m.name, m.message.split(" ", 1)[0]) for t, m in read["/log"]]
    assert sorted(logged) == sorted((round(t * 1e9), s, k) for t, s, k in rows)
    placed = next(m for _, m in read["/log"] if m.message.startswith("block_placed "))
    assert json.loads(placed.message.split(" ", 1)[1])["kind"] == "block_placed"


def test_the_run_report_links_the_mcap_file_and_the_3d_view(run):
    for name in ("session.mcap", "view3d.html"):
        (run / name).unlink(missing_ok=True)
    written = make_report(run)  # writes both first: the recording has view frames
    html = (run / "report.html").read_text()
    assert {run / "session.mcap", run / "view3d.html"} <= set(written)
    assert "href='session.mcap'" in html and "File &gt; Open local file" in html and "href='view3d.html'" in html
    assert "window.VIEW3D_DATA = {" in (run / "view3d.html").read_text()  # the page with its data inlined
    (run / "view3d.html").unlink()
    make_run_report(run, pdf=False)
    assert "view3d.html" not in (run / "report.html").read_text()  # no link to a missing page


def test_the_study_report_links_what_each_session_folder_has(tmp_path):
    from deploy.studies.report import _view_links

    both, none = tmp_path / "sessions" / "p1", tmp_path / "sessions" / "p2"
    both.mkdir(parents=True)
    none.mkdir()
    (both / "session.mcap").write_bytes(b"")
    (both / "view3d.html").write_text("")
    assert str(_view_links(tmp_path, both)) == ("<a href='sessions/p1/view3d.html'>3D view</a>, "
                                                "<a href='sessions/p1/session.mcap'>MCAP</a>")
    assert _view_links(tmp_path, none) == "—"
