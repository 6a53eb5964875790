"""numba checks a cached kernel against its own module only, so the kernels package keeps its cache for one
state of all its modules: an edit of any of them drops every cache file (planner/engine/kernels/__init__.py)."""
from __future__ import annotations

from planner.engine.kernels import _drop_stale_cache


def test_an_edit_of_any_kernel_module_drops_the_whole_cache(tmp_path):
    (tmp_path / "temporal.py").write_text("def times(): return 1\n")
    (tmp_path / "search.py").write_text("def run(): return 2\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    for name in ("search.run-10.py312.nbi", "search.run-10.py312.1.nbc"):
        (cache / name).write_bytes(b"compiled")
    assert _drop_stale_cache(tmp_path)  # built from sources it cannot vouch for: dropped
    assert not list(cache.glob("*.nb?"))
    (cache / "search.run-10.py312.nbi").write_bytes(b"compiled")  # compiled again from these sources
    assert not _drop_stale_cache(tmp_path) and (cache / "search.run-10.py312.nbi").exists()  # kept
    (tmp_path / "temporal.py").write_text("def times(): return 1000\n")  # only the callee's module changes
    assert _drop_stale_cache(tmp_path)
    assert not (cache / "search.run-10.py312.nbi").exists()  # the caller's copy goes too
