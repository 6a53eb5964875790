"""The hot loops of the critical-path tabu search (critical_tabu.py) as array code, compiled by numba
where it is installed (a project dependency) and run as plain Python otherwise: the same functions
either way, so the two paths take the same decisions (tests/engine compares them; set
NUMBA_DISABLE_JIT=1 or MIXTEAM_PURE_PYTHON=1 for the plain path).

A problem is a tuple P of arrays (``problem_arrays``): durations dur[i, a] (-1 where member a may not
do i, after the decision authority), the capable members as CSR lists, each subtask's unary resource
(-1: none), releases, deadlines, precedence successors / predecessors with lags (eq. 7), the windows
(eq. 8) as backward edges, and the preference bounds (eqs. 16-17) and the load cap (003 eq. 12, the
max-workload objective's bound) that a move must keep, and every subtask's sink arc weight (0 for
the makespan; soft deadlines set it, ``search.retarget``) and the soft-deadline flag (flags[3]). A
solution is an allocation assign[i] and, for every unary machine k (members 0..m-1, then resources),
its order seq[k, :slen[k]].

The modules: this one (the ``jit`` decorator, the tolerance, the random stream), which the others use;
``temporal`` (heads, tails and makespan on the temporal network: ``times``); ``moves`` (the
neighbourhood: the candidate moves with their estimates, ``gen_moves``, and applying one,
``apply_move``); ``search`` (the tabu keys of a move and the search loop, ``run``, with its work arrays,
``workspace``), which uses the other two.

numba's on-disk cache (cache=True) is checked against the source of the module a kernel is defined in
only: a kernel that calls kernels of another of these modules would keep its cached copy of them when
only that other module changes (search.run, say, after an edit of temporal.times). So the cache is kept
for one state of the whole package: ``_drop_stale_cache`` removes every cache file of the package when
any of its modules' sources differ from those the cache was built from (in __pycache__; under
NUMBA_CACHE_DIR, where it is set, delete the package's files there by hand after editing a kernel).
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

EPS = 1e-9

if os.environ.get("MIXTEAM_PURE_PYTHON"):
    HAVE_NUMBA = False
else:
    try:
        import numba
        HAVE_NUMBA = not numba.config.DISABLE_JIT
    except ImportError:  # pragma: no cover - numba is a dependency; the plain path still works
        numba = None
        HAVE_NUMBA = False


def _drop_stale_cache(here: Path = Path(__file__).resolve().parent) -> bool:
    """Remove the package's numba cache files when its sources changed since they were built; True if so."""
    cache = here / "__pycache__"
    digest = hashlib.sha256(b"".join(f.read_bytes() for f in sorted(here.glob("*.py")))).hexdigest()
    stamp = cache / "kernels-sources.sha256"
    try:
        if stamp.read_text() == digest:
            return False
    except OSError:
        pass
    stale = list(cache.glob("*.nbi")) + list(cache.glob("*.nbc"))
    for f in stale:
        f.unlink(missing_ok=True)
    try:
        cache.mkdir(exist_ok=True)
        tmp = stamp.with_suffix(f".{os.getpid()}")
        tmp.write_text(digest)
        tmp.replace(stamp)  # atomic: a process beside this one reads the old digest or the new
    except OSError:  # a read-only install: numba will not cache there either
        pass
    return bool(stale)


if HAVE_NUMBA:
    _drop_stale_cache()


def jit(f):
    if HAVE_NUMBA:
        return numba.njit(cache=True, nogil=True)(f)
    return f


# --- random numbers: Park-Miller, identical in compiled and plain code ------------------------------------
@jit
def rnd(ctl):
    """Uniform in (0, 1); the state is ctl[2]."""
    s = (ctl[2] * 48271) % 2147483647
    ctl[2] = s
    return s / 2147483647.0


@jit
def randint(ctl, a, b):
    """Uniform integer in [a, b]."""
    s = (ctl[2] * 48271) % 2147483647
    ctl[2] = s
    return a + s % (b - a + 1)
