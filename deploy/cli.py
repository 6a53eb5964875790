"""The ``mixteam`` command."""
from __future__ import annotations

import sys
from pathlib import Path

import click

from protocols.messages import AUTHORITY_MODES


@click.group(context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
def main() -> None:
    """mixteam: mixed human-robot teams, each member its own process and Zenoh peer.

    Run a team session from a team file, replay a recording, write the protocol's
    schema, or run a benchmark. Every command explains its options with --help.
    """


@main.command()
@click.argument("teamfile", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--seed", type=int, default=None, help="Seed for every peer (default: the team file's seed).")
@click.option("--clock", "clock_mode", type=click.Choice(["realtime", "fast", "lockstep"]), default=None,
              help="realtime: wall-clock pace; fast: --speed times real time; lockstep: each tick waits for "
                   "every simulated member (reproducible from the seed). Default: the team file's.")
@click.option("--speed", type=float, default=None, help="Simulated seconds per wall second in fast mode.")
@click.option("--max-time", type=float, default=None, help="End the session after this many simulated seconds.")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Run folder for session.sqlite, summary.json and one log per peer "
                   "(default: runs/<team>-<date>-<time>).")
@click.option("--persona", default=None, help="Persona preset of the simulated participant(s) (deploy/personas.toml: "
                                               "lead, collaborative-lead, collaborative-follow, follow, ...).")
@click.option("--pattern", type=click.Choice(["A", "B", "C", "D"]), default=None,
              help="The study's color pattern (A-D: 9, 12, 6, 9 partially known spots).")
@click.option("--authority", type=click.Choice(AUTHORITY_MODES), default=None,
              help="Fetch/build team: who allocates the work (manual: the participant allocates everything; "
                   "semi: the participant picks its own subtasks; autonomous: the robot). Default: the team file's.")
@click.option("--preference", type=click.Choice(["positive", "neutral", "negative"]), default=None,
              help="Fetch/build team: how the robot treats the participant's fetch-or-build preference "
                   "(positive: at most one non-preferred subtask; negative: at most one preferred).")
@click.option("--quiet", is_flag=True, help="No progress bar.")
@click.option("--live", is_flag=False, flag_value="127.0.0.1:0", default=None, metavar="[HOST:PORT]",
              help="Serve the experimenter's read-only live view (board, schedule, belief, members' liveliness and "
                   "lag, rejections and faults) on HOST:PORT (alone: a free port on 127.0.0.1); wall clock only.")
@click.option("--view3d", is_flag=False, flag_value="127.0.0.1:0", default=None, metavar="[HOST:PORT]",
              help="Serve the live 3D view of the lab (bodies, zones, the warning light, paths ahead; it follows the "
                   "session, scrub back with its slider) on HOST:PORT (alone: a free port on 127.0.0.1); wall clock "
                   "only. `mixteam view3d RUN` writes it as one HTML file afterwards.")
def run(teamfile: Path, seed, clock_mode, speed, max_time, out, persona, pattern, authority, preference,
        quiet, live, view3d) -> None:
    """Run a team session: every peer of TEAMFILE as its own process.

    Waits until every member's liveliness token is up, runs the clock until a peer
    ends the session (or --max-time), stops every process it started and writes
    DIR/session.sqlite and DIR/summary.json. Exits 1 if a peer failed to start or
    died, 3 if the session hit its time limit.
    """
    import time

    import msgspec

    from deploy.run.launcher import LaunchError, Launcher
    from deploy.team.teamfile import TeamFileError, load_team, with_choices

    try:
        team = load_team(teamfile)
        clock = team.clock
        changes = {k: v for k, v in (("mode", clock_mode), ("speed", speed), ("max_time", max_time)) if v is not None}
        clock = msgspec.structs.replace(clock, **changes) if changes else clock
        team = with_choices(team, persona=persona, pattern=pattern, authority=authority, preference=preference)
        out = out or Path("runs") / f"{team.team}-{time.strftime('%Y%m%d-%H%M%S')}"
        result = Launcher(team, out, seed=seed, clock=clock, progress=not quiet, live=live,
                          view3d=view3d).run()
    except (TeamFileError, LaunchError, ValueError) as e:
        raise click.ClickException(str(e)) from None
    click.echo(f"run folder: {out}")
    sys.exit(result.exit_code)


@main.command()
@click.argument("studyfile", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--participants", type=click.IntRange(min=1), default=None,
              help="Simulated participants (default: the study file's; groups are scaled to it).")
@click.option("--seed", type=int, default=None, help="Seed of the study's design and sessions (default: the file's).")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Study folder: every session's run folder, summary.json and the figures "
                   "(default: runs/<study>-<date>-<time>). Give an existing one to resume it.")
@click.option("--jobs", type=click.IntRange(min=1), default=None,
              help="Sessions at once (default: the study file's, else one per core; with --cluster local, "
                   "its workers).")
@click.option("--cluster", default=None, metavar="ADDRESS",
              help="Run the sessions on the Dask scheduler at ADDRESS (e.g. tcp://10.0.0.5:8786; start it with "
                   "`dask scheduler`, workers with `dask worker ADDRESS --nthreads 1`), or `local` for a Dask "
                   "cluster on this machine. Results and analyses are the same either way.")
@click.option("--explain", type=click.Choice(["table", "markdown", "json"]), is_flag=False, flag_value="table",
              default=None, help="Run nothing: list every parameter of the study's personas and planner with its "
                                 "value, what it means and where it comes from (the paper, a measurement of ours, "
                                 "our choice); `--explain markdown` or `--explain json` for those formats.")
def study(studyfile: Path, participants, seed, out, jobs, cluster, explain) -> None:
    """Run a study: many team sessions on simulated participants, then its analyses.

    Each session is a full team run (its own processes) in DIR/sessions/; a study that is
    interrupted resumes from its folder without redoing finished sessions. Writes
    DIR/summary.json (every participant's sessions, the aggregates behind each figure and,
    under `parameters`, the --explain tables) and DIR/figures/.
    """
    if explain:
        import json

        from deploy.studies import explain as ex

        try:
            sections = ex.explain(studyfile)
        except ValueError as e:
            raise click.ClickException(str(e)) from None
        if explain == "json":
            click.echo(json.dumps(sections, indent=1))
        elif explain == "markdown":
            click.echo(ex.markdown(sections))
        else:
            ex.print_tables(sections)
        return
    from deploy.studies.study import run_study

    try:
        folder, _ = run_study(studyfile, participants=participants, seed=seed, out=out, jobs=jobs, cluster=cluster)
    except ValueError as e:
        raise click.ClickException(str(e)) from None
    click.echo(f"study folder: {folder}")


@main.command()
@click.argument("target")
@click.option("--release", is_flag=True, help="release the stop (the team resumes from where physics left it)")
@click.option("--reason", default="", help="why (recorded with the message)")
@click.option("--team", default=None, help="the team's name, when TARGET is an endpoint")
def estop(target: str, release: bool, reason: str, team: str | None) -> None:
    """Engage the emergency stop of a running team (TARGET: its run folder, its team file with a fixed router,
    or an endpoint with --team): every robot holds, nothing new starts; --release lets it go on."""
    from deploy.run.estop_command import EstopError, send_estop

    try:
        t = send_estop(target, engaged=not release, reason=reason, team=team)
    except EstopError as e:
        raise click.ClickException(str(e)) from None
    click.echo(f"emergency stop {'released' if release else 'engaged'} at team time {t:.1f} s")


@main.command()
@click.argument("rundir", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("--speed", type=float, default=1.0, show_default=True,
              help="Replay speed: simulated seconds per wall second (0 = as fast as possible).")
@click.option("--connect", multiple=True, help="Zenoh endpoint to connect to (repeatable).")
@click.option("--listen", multiple=True, help="Zenoh endpoint to listen on (repeatable; default tcp/127.0.0.1:7447 "
                                                 "when no --connect is given).")
@click.option("--live", is_flag=False, flag_value="127.0.0.1:0", default=None, metavar="[HOST:PORT]",
              help="Serve the experimenter's live view of the replay on HOST:PORT (alone: a free port on 127.0.0.1).")
@click.option("--view3d", is_flag=False, flag_value="127.0.0.1:0", default=None, metavar="[HOST:PORT]",
              help="Serve the recording's 3D view for scrubbing on HOST:PORT (alone: a free port on 127.0.0.1) until "
                   "Ctrl-C. Alone it publishes nothing; with --live, --connect or --listen the recording is "
                   "published as well.")
def replay(rundir: Path, speed: float, connect, listen, live, view3d) -> None:
    """Publish the recording of RUNDIR again, on the same keys, at any speed
    (or, with --view3d alone, only show its 3D view)."""
    from deploy.record.replay import replay_run

    server = None
    try:
        if view3d is not None:
            from deploy.web.view3d import serve_recording

            server = serve_recording(rundir, view3d)
            click.echo(f"3D view: {server.url}", err=True)
        if view3d is None or live is not None or connect or listen:
            n = replay_run(rundir, speed=speed, connect=tuple(connect), listen=tuple(listen), live=live,
                           on_live=lambda url: click.echo(f"live view: {url}", err=True))
            click.echo(f"replayed {n} messages")
        if server is not None:
            _serve_until_interrupted(server)
    except (FileNotFoundError, ValueError) as e:
        raise click.ClickException(str(e)) from None


def _serve_until_interrupted(server) -> None:
    import time

    click.echo("serving the 3D view; Ctrl-C to stop", err=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()


@main.command()
@click.argument("rundir", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="The HTML file to write (default: RUNDIR/view3d.html).")
def view3d(rundir: Path, out: Path | None) -> None:
    """Write the 3D view of RUNDIR as one self-contained HTML file.

    The page (our own WebGL2 renderer) and the whole recorded view are inlined: it opens
    from file:// with no server and fetches nothing (a 900 s session is a few MB). Orbit with
    the mouse, scrub with the slider, play at any speed. To serve it instead:
    `mixteam replay RUNDIR --view3d`.
    """
    from deploy.web.view3d import Timeline, write_static_page

    try:
        timeline = Timeline.from_recording(rundir)
        path = write_static_page(timeline, out or rundir / "view3d.html")
    except (FileNotFoundError, ValueError) as e:
        raise click.ClickException(str(e)) from None
    click.echo(f"3D view: {path} ({len(timeline.frames)} frames, {timeline.duration:.0f} s)")


@main.command()
@click.argument("rundir", type=click.Path(exists=True, file_okay=False, path_type=Path))
def report(rundir: Path) -> None:
    """Draw the report of a run folder (report.html, report.pdf and the PNG figures: outcome, measures,
    Gantt charts, board timeline, belief traces; fetch/build: 003/001's measures; a session in physics
    also gets session.mcap, as `mixteam export` writes it, linked from the page) or of a study folder
    (report.html: findings, figures, design, parameters, links to each session's report, 3D view, MCAP)."""
    from deploy.studies.report import make_report

    try:
        for path in make_report(rundir):
            click.echo(f"wrote {path}")
    except (FileNotFoundError, ValueError) as e:
        raise click.ClickException(str(e)) from None


@main.command()
@click.argument("rundir", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("--mcap", "mcap_file", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="The MCAP file to write (default: RUNDIR/session.mcap; replaced if it exists).")
@click.option("--format", "table_format", type=click.Choice(["csv", "parquet"]), default=None,
              help="A lab study folder (mixteam console): write its tidy tables in this format to DIR/export/.")
def export(rundir: Path, mcap_file: Path | None, table_format: str | None) -> None:
    """Export the recording of RUNDIR as an MCAP file for Foxglove (File > Open local file): the lab in 3D
    (/tf, /scene: bodies, zones by state, member labels), every message but the tick noise as /log, the
    schedule, board and belief, the robots' joints and the light as JSON channels. Log times are simulated
    seconds from the session's start (Foxglove shows them as January 1970).

    Given a lab study folder (one `mixteam console` made), write its tidy tables instead (participants,
    sessions, questionnaire items and scales, SAGAT answers and SA scores) to DIR/export/ (--format csv, the
    default, or parquet)."""
    from deploy.studies.lab import STUDY_FILE

    if (rundir / STUDY_FILE).exists() and mcap_file is None:
        from deploy.studies.lab_export import export as export_tables

        try:
            paths = export_tables(rundir, table_format or "csv")
        except ValueError as e:
            raise click.ClickException(str(e)) from None
        for path in paths:
            click.echo(f"wrote {path}")
        return
    if table_format is not None:
        raise click.ClickException(f"{rundir} is not a lab study folder (no {STUDY_FILE}): --format is for those; "
                                   "a run folder exports as MCAP")
    from deploy.record.mcap_export import export_mcap

    try:
        res = export_mcap(rundir, mcap_file)
    except FileNotFoundError as e:
        raise click.ClickException(str(e)) from None
    click.echo(f"wrote {res.path}: {sum(res.messages.values())} messages on {len(res.messages)} channels, "
               f"{res.size / 1e6:.1f} MB in {res.seconds:.1f} s")


@main.command()
@click.argument("studydir", type=click.Path(file_okay=False, path_type=Path))
@click.option("--study", "study_file", type=click.Path(exists=True, dir_okay=False, path_type=Path), default=None,
              help="The study file (deploy/lab-study-*.toml) a new STUDYDIR is made from; copied into it.")
@click.option("--host", default="127.0.0.1", show_default=True,
              help="Where the console and the participant's page listen (0.0.0.0: the lab's network too).")
@click.option("--port", type=int, default=8740, show_default=True, help="Their port (0: a free one).")
def console(studydir: Path, study_file: Path | None, host: str, port: int) -> None:
    """Serve a lab study with people: the experimenter's console (enrol participants under pseudonymous ids,
    their condition order and step, login codes, the task sessions, the live view, e-stop, notes, withdrawal)
    and the participant's page, which takes them through the study's procedure. Everything is kept in
    STUDYDIR/study.sqlite as it happens: stop and start the console again without losing anyone's place.
    `mixteam export STUDYDIR` writes the data as tables."""
    from deploy.lab.console_command import open_console, serve_forever
    from deploy.studies.labdb import LabError
    from deploy.studies.procedure import ProcedureError

    try:
        app, server = open_console(studydir, study_file, host, port)
    except (LabError, ProcedureError, OSError, RuntimeError) as e:
        raise click.ClickException(str(e)) from None
    base = app.public_url
    click.echo(f"study: {app.study.proc.study.title or app.study.proc.study.name} in {studydir}")
    click.echo(f"participants open: {base}")
    click.echo(f"console (the experimenter's; keep this link to yourself): {base}console/login?key="
               f"{app.keys.experimenter_password}")
    click.echo("Ctrl-C to stop", err=True)
    serve_forever(app, server)


@main.command()
@click.argument("rundir", type=click.Path(path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON instead of a table.")
def audit(rundir: Path, as_json: bool) -> None:
    """Check a recording: every subtask done once, nothing acted on twice, board = world at the end, every
    failure followed by a new schedule. Exit 1 on a violation."""
    import json as _json

    from deploy.record.audit import AuditError, audit as run_audit, print_report

    try:
        rep = run_audit(rundir)
    except AuditError as e:
        raise click.ClickException(str(e)) from None
    if as_json:
        click.echo(_json.dumps(rep.as_dict(), indent=2))
    else:
        print_report(rep)
    if not rep.ok:
        raise SystemExit(1)


@main.group()
def protocol() -> None:
    """The wire protocol: schema and documentation for other languages."""


@protocol.command("schema")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=Path("protocols/schema"),
              show_default=True, help="Folder for messages.schema.json and PROTOCOL.md.")
def protocol_schema(out: Path) -> None:
    """Write the JSON Schema of every message and the protocol document (keys, publishers, listeners)."""
    from protocols.schema import write_schema

    for path in write_schema(out):
        click.echo(f"wrote {path}")


@main.command()
@click.argument("name", type=click.Choice(["protocol", "planner", "scheduler", "study", "session"]))
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Also write the figures as JSON here (with the machine, the commit and the date).")
@click.option("--quick", is_flag=True, help="A short run (fewer repetitions or instances) to check it works.")
def bench(name: str, out: Path | None, quick: bool) -> None:
    """Run a benchmark: prints its figures as a table, next to the issue's targets."""
    from deploy.bench import run_bench

    try:
        run_bench(name, out, quick=quick)
    except (RuntimeError, ValueError, ImportError) as e:
        raise click.ClickException(str(e)) from None


from deploy.solve_command import solve  # noqa: E402 - the engine's command lives beside its module

main.add_command(solve)

from deploy.team.keys_command import keys  # noqa: E402 - the team's credentials and TLS material

main.add_command(keys)

if __name__ == "__main__":
    main()
