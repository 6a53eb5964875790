"""A study kind is one object with its hooks, registered once (deploy/studies/kinds.py): a new kind is one
subclass, and the study flows through its hooks: run, parameters, then the report's findings, figures and design."""
from __future__ import annotations

import json

import pytest

from deploy.studies import kinds
from deploy.studies.base import StudyKind
from deploy.studies.study import run_study


class Tiny(StudyKind):
    name = "tiny"
    title = "Tiny study (a test)"
    captions = {"f.png": ("Tiny figure", "000 Fig. 1", "what the tiny figure shows")}

    def run(self, path, raw, *, participants, seed, out, jobs, console, cluster):
        (out / "figures").mkdir(parents=True)
        (out / "figures" / "f.png").write_bytes(b"\x89PNG\r\n\x1a\n")
        n = participants or raw["n"]
        summary = {"study": "tiny", "participants": n, "seed": seed, "team": "deploy/tiny.toml",
                   "sessions": [{"participant": i, "persona": "p", "order": ["a", "b"], "seed": 10 + i}
                                for i in range(n)],
                   "findings": [{"finding": "tiny thing", "figure": "000 Fig. 1", "value": "3", "holds": True,
                                 "origin": "emerged"}],
                   "figure_files": ["figures/f.png"]}
        (out / "summary.json").write_text(json.dumps(summary))
        return summary

    def parameters(self, path, raw):
        return [{"section": "the tiny file", "of": "tiny", "note": str(path),
                 "rows": [{"parameter": "n", "value": raw["n"], "meaning": "how many", "source": "choice",
                           "where": "ours"}]}]


def test_a_new_study_kind_is_one_subclass_and_flows_through_its_hooks(tmp_path, monkeypatch):
    monkeypatch.setitem(kinds.KINDS, "tiny", Tiny())
    study = tmp_path / "tiny-study.toml"
    study.write_text('study = "tiny"\nn = 2\n')
    out, summary = run_study(study, participants=3, seed=7, out=tmp_path / "out", jobs=1)
    assert summary["parameters"][0]["rows"][0]["value"] == 2  # the kind's parameter hook, in the summary
    assert json.loads((out / "summary.json").read_text())["parameters"] == summary["parameters"]
    page = (out / "report.html").read_text()
    assert "Tiny study (a test)" in page  # the kind's title
    assert "Tiny figure (000 Fig. 1)" in page and "what the tiny figure shows" in page  # its captions
    assert "tiny thing" in page and "10, 11, 12" not in page  # its findings; one seed per participant's row
    assert page.count("<td>a → b</td>") == 3  # the default design: one row per participant with its order


def test_a_kind_that_is_not_reported_draws_no_report(tmp_path, monkeypatch):
    class Quiet(Tiny):
        name = "quiet"
        reported = False

    monkeypatch.setitem(kinds.KINDS, "quiet", Quiet())
    study = tmp_path / "q.toml"
    study.write_text('study = "quiet"\nn = 1\n')
    out, summary = run_study(study, participants=None, seed=1, out=tmp_path / "out", jobs=1)
    assert "parameters" not in summary and not (out / "report.html").exists()


def test_an_unknown_study_names_the_known_ones_and_writes_nothing(tmp_path):
    study = tmp_path / "x.toml"
    study.write_text('study = "kiting"\n')
    with pytest.raises(ValueError, match="unknown study 'kiting'; known studies: kitting, fetchbuild, faults, pilot"):
        run_study(study, participants=None, seed=1, out=tmp_path / "out", jobs=1)
    assert not (tmp_path / "out").exists()
