"""`mixteam keys`: a team's credentials, the router's dictionary and TLS material (deploy/team/security.py)."""
from __future__ import annotations

from pathlib import Path

import click


@click.command("keys", context_settings={"help_option_names": ["-h", "--help"]})  # also when called alone
@click.argument("teamfile", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--out", "out", type=click.Path(file_okay=False, path_type=Path), required=True,
              help="A new (or empty) folder for the keys; it is made 0700 and every secret in it 0600.")
@click.option("--host", "hosts", multiple=True,
              help="Another name or address of the router for its TLS certificate (repeatable), e.g. its LAN "
                   "address; 127.0.0.1, localhost and the team file's router host are always in it.")
def keys(teamfile: Path, out: Path, hosts: tuple[str, ...]) -> None:
    """Make the keys of TEAMFILE's team in OUT: one credential per member and for the experimenter
    (credentials/<name>.json, 0600), the router's usrpwd dictionary (users.txt), a team CA (ca.pem)
    with the router's certificate (router.pem, router.key), and the tablet gateway's token key.

    \b
    Point the team file at the folder to use them:
      [security]
      enabled = "on"        # or "auto": on when the router listens off loopback
      keys = "OUT"
    Give each external member (a tablet, a robot) its credentials/<name>.json and ca.pem, never
    another member's. The access-control list is made from the team at every run (protocols/keys.py).
    """
    from .security import SecurityError, make_keys
    from .teamfile import TeamFileError, load_team

    try:
        team = load_team(teamfile)
        folder = make_keys(team, out, hosts=hosts)
    except (TeamFileError, SecurityError, ValueError) as e:
        raise click.ClickException(str(e)) from None
    names = sorted(p.stem for p in (folder.root / "credentials").glob("*.json"))
    click.echo(f"wrote the keys of team {team.team!r} in {folder.root}: credentials for {', '.join(names)}; "
               f"users.txt, ca.pem, router.pem, router.key, gateway.secret")
