"""The manual (docs/, mkdocs.yml, issue 27): its generated pages (the protocol, the parameter table, the CLI
reference, written by deploy/docs_pages.py) are what the code writes now, and the site builds with
`mkdocs build --strict`, so that a broken link, a missing anchor or a page left out of the nav fails the suite."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from deploy import docs_pages

from .conftest import REPO


@pytest.mark.parametrize("page", sorted(docs_pages.PAGES))
def test_generated_page_is_fresh(page):
    path = REPO / "docs" / page
    assert path.exists(), f"docs/{page} is missing: run `{docs_pages.COMMAND}` (or make docs)"
    assert path.read_text() == docs_pages.PAGES[page](), (
        f"docs/{page} is stale: run `{docs_pages.COMMAND}` (or make docs)")


def test_check_names_the_stale_page_and_the_command(tmp_path):
    (tmp_path / "reference").mkdir()
    (tmp_path / "reference" / "cli.md").write_text("an old page\n")
    problems = docs_pages.stale(tmp_path)
    assert f"docs/reference/cli.md is stale: run `{docs_pages.COMMAND}` (or make docs)" in problems
    assert f"docs/reference/protocol.md is missing: run `{docs_pages.COMMAND}` (or make docs)" in problems
    docs_pages.write(tmp_path)
    assert docs_pages.stale(tmp_path) == []


def test_cli_reference_has_every_command():
    from deploy.cli import main

    text = (REPO / "docs" / "reference" / "cli.md").read_text()
    for name in main.commands:
        assert f"## `mixteam {name}`" in text
    assert "## `mixteam protocol schema`" in text and "Usage: mixteam protocol schema" in text


def test_every_page_is_in_the_nav():
    nav = (REPO / "mkdocs.yml").read_text()
    pages = sorted(p.relative_to(REPO / "docs").as_posix() for p in (REPO / "docs").rglob("*.md"))
    assert pages and [p for p in pages if f": {p}" not in nav] == []


def test_site_builds_strictly(tmp_path):
    try:
        import material  # noqa: F401 - the theme; mkdocs comes with it
    except ImportError:
        pytest.fail("mkdocs-material is missing: it is in the test extra (pip install -e '.[test]'; make test does it)")
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--config-file", str(REPO / "mkdocs.yml"),
                        "--site-dir", str(tmp_path / "site")], cwd=REPO, capture_output=True, text=True,
                       timeout=120, env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert r.returncode == 0, f"mkdocs build --strict failed:\n{r.stdout}\n{r.stderr}"
    for page in ("index.html", "reference/cli/index.html", "reference/protocol/index.html",
                 "reference/parameters/index.html", "teams/pilot/index.html"):
        assert (tmp_path / "site" / page).exists(), page


def test_readme_is_the_newcomers_page():
    text = (REPO / "README.md").read_text()
    assert len(text.splitlines()) < 200
    assert "make demo    # run the main job" in text and "make test    # run the tests" in text
    assert "docs/" in text
