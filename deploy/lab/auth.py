"""Who may use a lab study's pages: the study's keys folder (STUDYDIR/keys, 0700) holds the token key and one
credential per enrolled participant and the experimenter, so that the tablet gateway's hook
(``deploy.team.security.issue_token`` / ``verify_token``) signs and checks their tokens. A participant's page
logs in with a short code the console shows (then its token is in the page's URL); the experimenter's console
with the experimenter's password (then a token in an HttpOnly cookie)."""
from __future__ import annotations

import hmac
import json
import os
import secrets
from pathlib import Path

from deploy.team.security import EXPERIMENTER, SecurityError, TeamKeysFolder, issue_token, verify_token


def _write_secret(path: Path, text: str) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(text)


class StudyKeys:
    def __init__(self, folder: Path):
        self.root = Path(folder) / "keys"
        self.root.mkdir(mode=0o700, exist_ok=True)
        (self.root / "credentials").mkdir(mode=0o700, exist_ok=True)
        if not (self.root / "gateway.secret").exists():
            _write_secret(self.root / "gateway.secret", secrets.token_hex(32))
        self.folder = TeamKeysFolder(self.root)
        if not self.folder.credential(EXPERIMENTER).exists():
            _write_secret(self.folder.credential(EXPERIMENTER),
                          json.dumps({"user": EXPERIMENTER, "password": secrets.token_urlsafe(18)}))

    @property
    def experimenter_password(self) -> str:
        return json.loads(self.folder.credential(EXPERIMENTER).read_text())["password"]

    def password_ok(self, given: str) -> bool:
        return hmac.compare_digest(given.encode(), self.experimenter_password.encode())

    def enrolled(self, pid: str) -> None:
        """A participant's credential file: what lets issue_token sign for them (no secret of theirs in it)."""
        _write_secret(self.folder.credential(pid), json.dumps({"participant": pid}))

    def withdrawn(self, pid: str) -> None:
        self.folder.credential(pid).unlink(missing_ok=True)

    def token(self, who: str, hours: float) -> str:
        return issue_token(self.folder, who, ttl=hours * 3600.0)

    def who(self, token: str | None) -> str:
        """The participant (or the experimenter) a token stands for; SecurityError if none, forged or expired."""
        if not token:
            raise SecurityError("no login token: log in with the code the experimenter gives you")
        who = verify_token(self.folder, token)
        if not self.folder.credential(who).exists():
            raise SecurityError(f"{who} is no longer enrolled")
        return who


__all__ = ["StudyKeys", "SecurityError", "EXPERIMENTER"]
