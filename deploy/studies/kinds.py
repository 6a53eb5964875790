"""The study kinds, registered once: a study file's ``study = "..."`` names one of ``KINDS``."""
from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from .base import StudyKind, UnknownStudy
from .faults import FaultsKind
from .fetchbuild import FetchBuildKind
from .kitting import KittingKind
from .pilot import PilotKind

KINDS: dict[str, StudyKind] = {k.name: k for k in (KittingKind(), FetchBuildKind(), FaultsKind(), PilotKind())}


def load_study_file(path: Path) -> dict[str, Any]:
    try:
        raw = tomllib.loads(Path(path).read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise ValueError(f"cannot read the study file {path}: {e}") from None
    if "study" not in raw:
        raise ValueError(f"{path}: say which study this is, e.g. study = \"kitting\"")
    return raw


def study_kind(name: str, path: Path | None = None) -> StudyKind:
    """The kind a study file names; a clear error for one not known."""
    try:
        return KINDS[name]
    except KeyError:
        raise ValueError(f"{path or 'the study file'}: unknown study {name!r}; known studies: "
                         f"{', '.join(KINDS)}") from None


def kind_of(summary: dict) -> StudyKind:
    """The kind of a study folder's summary, or one that shows what the summary holds."""
    return KINDS.get(summary.get("study", "?")) or UnknownStudy(summary.get("study", "?"))
