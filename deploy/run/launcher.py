"""``mixteam run``: start every peer of a team file as its own process, run the
clock until the session ends, stop everything, and leave the record.

The launcher is the team's Zenoh router (every peer connects to it) and, until a
world peer owns time, the clock. Peers are started with subprocess (fork+exec),
never forked from a process that holds a Zenoh session."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import msgspec
import zenoh
from rich.console import Console

from protocols import codec
from protocols.clock import ClockSource, ClockSpec, ClockWatch, LockstepStalled
from protocols.keys import TeamKeys
from protocols.messages import Fault, SessionEnd
from protocols.session import PeerSettings, ZenohSettings, free_endpoint, open_session
from protocols.security import LAUNCHER_SENDER, Guard, encode_dropped

from deploy.record.lag import pace_warnings, session_lags
from deploy.team.registry import peer_class
from deploy.team.resolve import member_params
from deploy.web.tablet import launch as tablet_launch
from deploy.team.security import SecurityError, check_keys, make_keys, roster, router_config, security_on, tls_on
from deploy.team.teamfile import ClockSettings, PeerEntry, TeamFile
from .processes import LaunchError, PeerProcess, RunResult, print_summary, scenario_outcome, write_peers

GRACE_SECONDS = 5.0
START_TIMEOUT = 30.0
# How long a restart waits for the dead process's liveliness token to go (its session's lease is 10 s). Zenoh counts
# tokens per key: a new instance's token declared while the old one is still up brings no PUT (and the old one's
# going no DELETE), so the launcher would take the new instance as listening before it is, and its tick be lost.
TOKEN_GONE_TIMEOUT = 15.0
RECORDER_CATCH_UP_S = 2.0  # a restarted recorder's time to fetch the members' caches before the session ends


def _with_recorder(team: TeamFile) -> TeamFile:
    if any(p.kind == "recorder" for p in team.peers):
        return team
    # restarted when it dies: what was published meanwhile comes from the members' caches (protocols.history)
    recorder = PeerEntry(name="recorder", kind="recorder", lockstep=False, restart="on-failure")
    return msgspec.structs.replace(team, peers=(recorder,) + team.peers)


class Launcher:
    def __init__(self, team: TeamFile, out: Path, *, seed: int | None = None, clock: ClockSettings | None = None,
                 console: Console | None = None, progress: bool = True, live: str | None = None,
                 view3d: str | None = None):
        self.team = _with_recorder(team)
        self.out = Path(out)
        self.seed = team.seed if seed is None else seed
        self.clock_settings = clock or team.clock
        self.console = console or Console(stderr=True)
        self.show_progress = progress
        self.live_address, self.live_view = live, None  # the experimenter's live view (deploy/web/live), HOST:PORT
        if live is not None and self.clock_settings.mode == "lockstep":
            raise LaunchError("the live view is for a team on the wall clock: run it with --clock realtime or fast")
        self.view3d_address, self.view3d = view3d, None  # the live 3D view (deploy/web/view3d), HOST:PORT
        if view3d is not None:
            from deploy.web.live import parse_address
            parse_address(view3d, "--view3d")  # a ValueError now, not once the router is up
        if view3d is not None and self.clock_settings.mode == "lockstep":
            raise LaunchError("the live 3D view is for a team on the wall clock (a lockstep run goes as fast as its "
                              "peers can): run it with --clock realtime or fast, or scrub the recording with "
                              "`mixteam replay RUN --view3d`")
        self.keys = TeamKeys(team.team)
        self.procs: dict[str, PeerProcess] = {}
        self.alive: set[str] = set()
        self.session_end: SessionEnd | None = None
        self.end_sender = ""
        self._lock = threading.Lock()
        self._seq = 0
        self.session: zenoh.Session | None = None
        self.endpoint = ""
        self.run_wall = 0.0
        self.retired: list[PeerProcess] = []  # earlier processes of restarted members
        self._to_restart: dict[str, tuple[PeerProcess, float]] = {}  # ended, waiting for its token to go
        try:
            self.roster = roster(self.team)
        except SecurityError as e:
            raise LaunchError(str(e)) from None
        self.guard = Guard(self.keys, self.roster)  # a session end is taken only from who may send one
        self._dropped: list = []  # drops seen on Zenoh's thread, reported from the loop
        self.secure = security_on(self.team)
        self.tls = self.secure and tls_on(self.team)
        self.team_keys = None
        if self.secure and self.team.zenoh.mode == "peer":
            raise LaunchError("[security] needs [zenoh] mode = \"client\": peers linked directly bypass the "
                              "router's access control")
        for p in self.team.peers:  # fail early on a kind nobody implements
            if not p.external:
                peer_class(p.kind)
        # On the wall clock a world owns time: it publishes each tick once its physics reached it (lockstep keeps
        # the launcher's clock: it waits for every acknowledgement, the world's among them).
        self.time_owner = next((p.name for p in self.team.peers if not p.external and self.clock_settings.mode != "lockstep"
                                and getattr(peer_class(p.kind), "owns_time", False)), None)
        if (why := tablet_launch.check_clock(self.team, self.clock_settings.mode)) is not None:
            raise LaunchError(why)
        self.tablet_urls: dict[str, str] = {}

    # --- callbacks (Zenoh's thread: record only) --------------------------------------
    def _on_token(self, sample: zenoh.Sample) -> None:
        member = self.keys.member_of(str(sample.key_expr))
        with self._lock:
            if sample.kind == zenoh.SampleKind.PUT:
                self.alive.add(member)
            else:
                self.alive.discard(member)

    def _token_up(self, member: str) -> bool:
        """The member's liveliness token is up (a dead process's lasts until its session's lease ends)."""
        with self._lock:
            return member in self.alive

    def _on_session(self, sample: zenoh.Sample) -> None:
        env = codec.decode(sample.payload.to_bytes())
        if isinstance(env, codec.DecodeError) or not isinstance(env.body, SessionEnd):
            return
        key = str(sample.key_expr)
        with self._lock:
            why = self.guard.check(key, env)
            if why is not None:
                self._dropped.append(self.guard.dropped(LAUNCHER_SENDER, key, env, why))
                return
        if self.session_end is None:
            self.end_sender = env.sender
            self.session_end = env.body

    def _report_drops(self) -> None:
        """Log what the launcher refused and put it on its audit key for the recording (not from
        Zenoh's callback thread)."""
        with self._lock:
            dropped, self._dropped = self._dropped, []
        for d in dropped:
            self.console.print(f"[yellow]dropped {d.kind} #{d.seq} from {d.sender!r} on {d.key}: {d.reason}[/]")
            if self.session is not None:
                self.session.put(self.keys.audit(LAUNCHER_SENDER), encode_dropped(d))

    # --- processes ---------------------------------------------------------------------
    def _spawn(self, entry: PeerEntry, endpoint: str, instance: int = 0) -> PeerProcess:
        try:
            params = member_params(entry.kind, entry.name, entry.params, dict(self.team.scenario_params))
        except (OSError, ValueError) as e:
            raise LaunchError(f"{entry.name}: cannot resolve its params ({entry.kind}): {e}") from None
        if entry.kind == "recorder":
            params.setdefault("path", str(self.out / "session.sqlite"))
        params = tablet_launch.with_url_file(entry.kind, entry.name, params, self.out)
        net = self.team.zenoh
        mesh = net.mode == "peer"
        zset = ZenohSettings(mode=net.mode, connect=(self._member_endpoint(endpoint),) + net.extra_connect,
                             listen=(free_endpoint(),) if mesh else (), gossip=mesh,
                             multicast_scouting=net.multicast_scouting,
                             credential=str(self.team_keys.credential(entry.name).resolve()) if self.team_keys else "",
                             root_ca=str(self.team_keys.ca.resolve()) if self.team_keys and self.tls else "")
        settings = PeerSettings(name=entry.name, kind=entry.kind, team=self.team.team, zenoh=zset, params=params,
                                lockstep=entry.lockstep and self.clock_settings.mode == "lockstep", seed=self.seed,
                                recording=str((self.out / "session.sqlite").resolve()), restarted=instance,
                                scenario=dict(self.team.scenario_params), roster=self.roster,
                                own_clock=self._own_clock() if entry.name == self.time_owner else None,
                                pace_ack_every=1 if self.time_owner and entry.name in self._paced_members() else 0)
        spec = self.out / "peers" / f"{entry.name}.json"
        spec.write_bytes(msgspec.json.encode(settings))
        pp = PeerProcess(entry, self.out / "logs" / f"{entry.name}.log", instance=instance)
        log = open(pp.log_path, "ab")
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        pp.proc = subprocess.Popen([sys.executable, "-m", "deploy.run.peer_main", str(spec)], stdout=log,
                                   stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env, start_new_session=True)
        log.close()
        pp.started = time.time()
        if entry.name in self.procs:
            self.retired.append(self.procs[entry.name])
        self.procs[entry.name] = pp
        return pp

    def _paced_members(self) -> tuple[str, ...]:
        """The simulated members a world-owned fast clock keeps within its slack (they acknowledge ticks)."""
        return tuple(p.name for p in self.team.peers if p.lockstep and not p.external and p.kind != "recorder"
                     and p.name != self.time_owner)

    def _own_clock(self) -> ClockSpec:
        cs = self.clock_settings
        return ClockSpec(cs.mode, cs.dt, cs.speed, members=self._paced_members() if cs.mode == "fast" else ())

    def _member_endpoint(self, endpoint: str) -> str:
        """Where the launcher's own members connect: loopback when the router listens on every address
        (the router's certificate names 127.0.0.1)."""
        host_port = endpoint.split("/", 1)[1]
        host, port = host_port.rsplit(":", 1)
        if host in ("0.0.0.0", "[::]"):
            return f"{endpoint.split('/', 1)[0]}/127.0.0.1:{port}"
        return endpoint

    def _secure_router(self, endpoint: str) -> tuple[str, str]:
        """Keys checked (or made in the run folder), the router's security config written beside the run;
        returns the endpoint (tls/ with TLS) and the config's path."""
        sec = self.team.security
        try:
            if sec.keys:
                self.team_keys = check_keys(self.team, sec.keys)
            elif any(p.external for p in self.team.peers):
                raise LaunchError("external members need their credentials before the run: make them with "
                                  "`mixteam keys TEAMFILE --out DIR` and set [security] keys = \"DIR\"")
            else:  # fresh keys for this run only
                self.team_keys = make_keys(self.team, self.out / "keys")
        except SecurityError as e:
            raise LaunchError(str(e)) from None
        if self.tls and endpoint.startswith("tcp/"):
            endpoint = "tls/" + endpoint[len("tcp/"):]
        path = self.out / "router.json"  # paths and the ACL only: no secret
        path.write_text(json.dumps(router_config(self.team, self.team_keys, self.tls), indent=2))
        return endpoint, str(path.resolve())

    def _reap(self) -> list[PeerProcess]:
        """Processes that ended since the last look."""
        ended = []
        for pp in self.procs.values():
            if pp.proc and pp.exit_code is None and (rc := pp.proc.poll()) is not None:
                pp.exit_code, pp.ended = rc, time.time()
                ended.append(pp)
        return ended

    def _poll(self) -> PeerProcess | None:
        """Reap ended processes, restart those whose policy says so; return one that died unexpectedly."""
        dead = None
        for pp in self._reap():
            entry = pp.entry
            if entry.restart == "on-failure" and pp.instance < entry.max_restarts and self.endpoint:
                self._to_restart[entry.name] = (pp, time.monotonic())
            elif not pp.expected_exit and dead is None:
                dead = pp
        for name, (pp, since) in list(self._to_restart.items()):
            gone = not self._token_up(name)
            waited = time.monotonic() - since
            if (gone or waited > TOKEN_GONE_TIMEOUT) and self.endpoint:
                del self._to_restart[name]
                self.console.print(f"restarting {name} (exit code {pp.exit_code}), restart {pp.instance + 1}"
                                   + ("" if gone else f" (its old liveliness token still up after {waited:.0f} s)"))
                self._spawn(pp.entry, self.endpoint, pp.instance + 1)
        return dead

    def _died_message(self, pp: PeerProcess) -> str:
        return (f"peer {pp.entry.name!r} ({pp.entry.kind}) died unexpectedly with exit code {pp.exit_code}; "
                f"last lines of {pp.log_path}:\n{pp.log_tail()}")

    def _wait_up(self, names: list[str], timeout: float) -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if (dead := self._poll()) is not None:
                raise LaunchError(f"peer {dead.entry.name!r} failed to start (exit code {dead.exit_code}); "
                                  f"last lines of {dead.log_path}:\n{dead.log_tail()}")
            with self._lock:
                missing = [n for n in names if n not in self.alive]
            if not missing:
                return
            time.sleep(0.01)
        raise LaunchError(f"no liveliness token within {timeout:.0f} s from: {', '.join(missing)}"
                          + "".join(f"\n--- {n} ---\n{self.procs[n].log_tail()}" for n in missing if n in self.procs))

    def _stop(self, pp: PeerProcess, sig: int) -> None:
        if pp.proc and pp.exit_code is None:
            pp.expected_exit = True
            try:
                pp.proc.send_signal(sig)
            except ProcessLookupError:
                pass

    def _recorder_back(self) -> None:
        """A recorder that is coming back after a crash gets the members' caches before they stop: the session
        ends once it is up again and has been for RECORDER_CATCH_UP_S (at most START_TIMEOUT)."""
        def back() -> bool:
            with self._lock:
                alive = set(self.alive)
            return all(pp.entry.name not in self._to_restart and pp.entry.name in alive
                       and time.time() - pp.started >= RECORDER_CATCH_UP_S
                       for pp in self.procs.values() if pp.entry.kind == "recorder"
                       and (pp.entry.name in self._to_restart or (pp.instance > 0 and pp.exit_code is None)))
        if not self.endpoint:
            return
        self._poll()  # a recorder that died a moment ago: its restart is due now
        if back():
            return
        self.console.print("waiting for the restarted recorder to take what the members cache")
        end = time.monotonic() + START_TIMEOUT
        while not back() and time.monotonic() < end:
            self._poll()
            time.sleep(0.05)

    def _stop_all(self) -> None:
        """SIGTERM every peer (the recorder last, so it sees the others go), SIGKILL after a grace period."""
        self._recorder_back()
        self.endpoint = ""  # no restarts from here on
        order = [pp for pp in self.procs.values() if pp.entry.kind != "recorder"]
        last = [pp for pp in self.procs.values() if pp.entry.kind == "recorder"]
        for group in (order, last):
            for pp in group:
                self._stop(pp, signal.SIGTERM)
            end = time.monotonic() + GRACE_SECONDS
            for pp in group:
                if pp.proc and pp.exit_code is None:
                    try:
                        pp.exit_code = pp.proc.wait(max(0.0, end - time.monotonic()))
                    except subprocess.TimeoutExpired:
                        pp.proc.kill()
                        pp.exit_code = pp.proc.wait()
                    pp.ended = time.time()

    # --- the run ---------------------------------------------------------------------------
    def run(self) -> RunResult:
        (self.out / "logs").mkdir(parents=True, exist_ok=True)
        (self.out / "peers").mkdir(parents=True, exist_ok=True)
        db = self.out / "session.sqlite"
        if db.exists():
            raise LaunchError(f"{db} exists already: give another --out folder, or remove the old run first")
        endpoint = self.team.zenoh.router or free_endpoint()
        secured = ""
        if self.secure:
            endpoint, secured = self._secure_router(endpoint)
        self.endpoint = endpoint
        wall0 = time.time()
        try:
            session = open_session(ZenohSettings(mode="router", listen=(endpoint,), gossip=self.team.zenoh.mode == "peer",
                                                 multicast_scouting=self.team.zenoh.multicast_scouting,
                                                 router_config=secured))
        except Exception as e:  # noqa: BLE001 - zenoh raises its own error type
            raise LaunchError(f"cannot open the team's router on {endpoint}: {e}") from None
        self.session = session
        (self.out / "endpoint.json").write_text(json.dumps({  # for `mixteam estop DIR` and other tools
            "router": self._member_endpoint(endpoint), "team": self.team.team,
            "keys": str(self.team_keys.root.resolve()) if self.team_keys else ""}))
        entities = [session.liveliness().declare_subscriber(self.keys.all_alive, self._on_token, history=True),
                    session.declare_subscriber(self.keys.session, self._on_session)]
        if self.live_address is not None:
            from deploy.web.live import start_for_launcher
            self.live_view = start_for_launcher(session, self.team, self.clock_settings.mode, self.live_address,
                                                self.out, self.console)
        if self.view3d_address is not None:
            from deploy.web.view3d import start_for_launcher as start_view3d
            self.view3d = start_view3d(session, self.team.team, self.view3d_address, self.out, self.console)
        clock = None
        outcome, reason = "failed", ""
        sim_time = 0.0
        try:
            self.console.print(f"[bold]{self.team.team}[/]: router on {endpoint}, clock {self.clock_settings.mode}, seed {self.seed}"
                               + (f", security on (keys {self.team_keys.root}{', TLS' if self.tls else ''})"
                                  if self.secure else ""))
            recorders = [p for p in self.team.peers if p.kind == "recorder"]
            for p in recorders:  # the recorder first, so it sees everything
                self._spawn(p, endpoint)
            self._wait_up([p.name for p in recorders], START_TIMEOUT)
            for p in self.team.peers:
                if p.kind != "recorder" and not p.external:
                    self._spawn(p, endpoint)
            self.tablet_urls = tablet_launch.wait_urls(
                self.team, self.out, lambda n: self.procs[n].proc.poll() is None, START_TIMEOUT)
            for name, url in self.tablet_urls.items():  # a person opens the page: the member joins then
                self.console.print(f"[bold]tablet for {name}: {url}[/] (the session starts when the page is open)")
            externals = [p.name for p in self.team.peers if p.external]
            if externals:
                self.console.print(f"waiting for external members to join at {endpoint}: {', '.join(externals)}")
                if self.team_keys is not None:  # where each one's credential is (never the secret itself)
                    for name in externals:
                        self.console.print(f"  {name}: credential {self.team_keys.credential(name)}"
                                           + (f", team CA {self.team_keys.ca}" if self.tls else ""))
            self._wait_up([p.name for p in self.team.peers], START_TIMEOUT + (300 if externals or self.tablet_urls else 0))
            self.lockstep_members = {p.name for p in self.team.peers if p.lockstep and p.kind != "recorder"}
            cs = self.clock_settings
            clock = ClockSource(session, self.keys, cs.mode, cs.dt, cs.speed, set(self.lockstep_members))
            if self.time_owner:  # tick 0 starts the session; from there the world's physics publishes time
                watch = ClockWatch(session, self.keys, self.time_owner)
                self._say_alive(clock)
                clock.step()
                clock.close()
                clock = watch
                self.console.print(f"time: {self.time_owner} owns the clock ({cs.mode}"
                                   + (f", up to x{cs.speed:g}" if cs.mode == "fast" else "") + ")")
            t_run = time.time()
            outcome, reason, sim_time = self._drive(clock)
            self.run_wall = time.time() - t_run
        except LaunchError as e:
            outcome, reason = "failed", str(e)
        except LockstepStalled as e:
            outcome, reason = "failed", f"lockstep stalled: {e}"
        except KeyboardInterrupt:
            outcome, reason = "failed", "interrupted by the user"
        finally:
            self._stop_all()
            if clock is not None:
                clock.close()
            for e in entities:
                e.undeclare()
            if self.live_view is not None:
                self.live_view.stop()
            if self.view3d is not None:
                self.view3d.stop()
            session.close()
        wall = time.time() - wall0
        summary = self._summary(outcome, reason, sim_time, wall, endpoint)
        try:  # how far each member's messages lagged the clock, from the recording
            summary["lag"] = session_lags(db)
        except Exception as e:  # noqa: BLE001 - a figure; the run's outcome stands without it
            summary["lag"] = {"error": f"cannot read the lags from {db}: {e}"}
        summary["pace_warnings"] = pace_warnings(summary)
        write_peers(db, self.retired + list(self.procs.values()))
        (self.out / "summary.json").write_text(json.dumps(summary, indent=2))
        print_summary(self.console, summary)
        return RunResult(outcome, reason, summary)

    def _drive(self, clock: ClockSource) -> tuple[str, str, float]:
        faults = sorted(self.team.faults, key=lambda f: f.at)
        cs = self.clock_settings
        progress = None
        if self.show_progress:
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
            progress = Progress(TextColumn("sim {task.completed:>7.1f} s / {task.total:.0f} s"), BarColumn(),
                                TextColumn("{task.fields[note]}"), TimeElapsedColumn(), console=self.console,
                                transient=True)
            progress.start()
            task = progress.add_task("run", total=cs.max_time, note="")
        last_draw = 0.0
        try:
            while True:
                if (dead := self._poll()) is not None:
                    return "failed", self._died_message(dead), clock.time
                if self._dropped:
                    self._report_drops()
                if self.session_end is not None:
                    return "completed", f"{self.end_sender}: {self.session_end.reason}", clock.time
                with self._lock:
                    alive = set(self.alive)
                for name in self.lockstep_members:  # a member that left is not waited for; one back is
                    if name not in alive and name in clock.waiting_for:
                        clock.forget(name)
                    elif name in alive and name not in clock.waiting_for and self._process_up(name):
                        clock.rejoin(name)  # (a killed member's token may outlive its process for a moment)
                # a fault lands between two ticks: every member done with this one, none told of the next
                settled = clock.settle(self._ending)
                while settled and faults and faults[0].at <= clock.time:
                    self._inject(faults.pop(0), clock)
                if self._restarting(alive):
                    time.sleep(0.01)  # lockstep holds time still while a member restarts
                    continue
                if isinstance(clock, ClockWatch) and self._owner_back(alive) and clock.silent_for() > 1.0:
                    clock.hand_over()  # a restarted world takes time over from where the team is
                if clock.time >= cs.max_time:
                    return "max_time", f"the session did not end within max_time = {cs.max_time:g} s", clock.time
                self._say_alive(clock)
                clock.step(self._ending)
                if progress and time.monotonic() - last_draw > 0.1:
                    progress.update(task, completed=clock.time, note=f"{len(self.alive)} members up")
                    last_draw = time.monotonic()
        finally:
            if progress:
                progress.stop()

    def _say_alive(self, clock) -> None:
        """The members up go with the next tick (Tick.alive): lockstep members take joins and leaves from there."""
        if isinstance(clock, ClockSource):
            with self._lock:
                clock.alive = tuple(sorted(self.alive))

    def _process_up(self, name: str) -> bool:
        pp = self.procs.get(name)
        return pp is None or pp.proc is None or pp.proc.poll() is None

    def _owner_back(self, alive: set[str]) -> bool:
        pp = self.procs.get(self.time_owner or "")
        return pp is not None and pp.instance > 0 and pp.exit_code is None and self.time_owner in alive

    def _restarting(self, alive: set[str]) -> bool:
        """A restarted lockstep member is not back yet (it fails the run if it never comes)."""
        if self.clock_settings.mode != "lockstep":
            return False
        if any(name in self.lockstep_members for name in self._to_restart):
            return True  # its old token is not gone yet
        waiting = [pp for pp in self.procs.values()
                   if pp.instance > 0 and pp.entry.name in self.lockstep_members and pp.entry.name not in alive
                   and pp.exit_code is None]
        for pp in waiting:
            if time.time() - pp.started > START_TIMEOUT:
                raise LaunchError(f"restarted peer {pp.entry.name!r} did not come back within {START_TIMEOUT:.0f} s; "
                                  f"last lines of {pp.log_path}:\n{pp.log_tail()}")
        return bool(waiting)

    def _any_unexpected_exit(self) -> bool:
        return any(pp.proc and pp.proc.poll() is not None and not pp.expected_exit for pp in self.procs.values())

    def _ending(self) -> bool:
        return self.session_end is not None or self._any_unexpected_exit()

    def _inject(self, fault, clock: ClockSource) -> None:
        pp = self.procs.get(fault.member)
        self.console.print(f"fault at t={clock.time:.1f} s: {fault.fault} {fault.member}")
        if fault.fault in ("kill", "terminate") and pp is not None:
            self._stop(pp, signal.SIGKILL if fault.fault == "kill" else signal.SIGTERM)
            try:  # gone before time moves on, so the fault lands on the same tick in every run
                pp.proc.wait(GRACE_SECONDS)
            except subprocess.TimeoutExpired:
                pp.proc.kill()
            end = time.monotonic() + TOKEN_GONE_TIMEOUT
            while self._token_up(fault.member) and time.monotonic() < end:
                time.sleep(0.005)  # and its token gone: the next tick says so to every lockstep member
            clock.forget(fault.member)
        else:  # a fault the member acts out itself
            body = Fault(member=fault.member, fault=fault.fault, detail=fault.detail)
            self._seq += 1
            key = self.keys.fault(fault.member)
            self.session.put(key, codec.encode(codec.make(self.keys.team, "launcher", self._seq, clock.time, body)))
            clock.note_sent("launcher", key, self._seq)

    # --- the record ---------------------------------------------------------------------------
    def _summary(self, outcome: str, reason: str, sim_time: float, wall: float, endpoint: str) -> dict:
        cs = self.clock_settings
        return {
            "team": self.team.team, "scenario": self.team.scenario, "seed": self.seed,
            "clock": {"mode": cs.mode, "dt": cs.dt, "speed": cs.speed, "max_time": cs.max_time},
            "outcome": outcome, "reason": reason,
            "sim_duration": round(sim_time, 6), "wall_duration": round(wall, 3),
            "run_wall_duration": round(self.run_wall, 3),  # from the first tick to the end (no start-up)
            "realtime_factor": round(sim_time / self.run_wall, 3) if self.run_wall > 0 else None,
            "clock_owner": self.time_owner or "launcher",
            "router": endpoint,
            "tablets": tablet_launch.without_tokens(self.tablet_urls),  # member -> the page's URL (kind "tablet")
            "peers": [{"name": pp.entry.name, "kind": pp.entry.kind, "pid": pp.pid, "exit_code": pp.exit_code,
                       "started": pp.started, "ended": pp.ended, "instance": pp.instance}
                      for pp in self.retired + list(self.procs.values())],
            "figures": dict(self.session_end.figures) if self.session_end else {},
            **scenario_outcome(self.team, self.session_end),
        }
