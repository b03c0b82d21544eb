"""Campaigns from Python against `hilsim campaign run` on the same plan:
the same runs.tsv and, run by run, the same status (the shipped
stuck-timing plan, 28 runs of the reference law in process)."""

import json
import subprocess

import pytest

from conftest import ROOT
import hilsim.campaign
from hilsim import HilsimError

PLAN = ROOT / "examples" / "campaigns" / "stuck-timing.ini"


def statuses(out):
    return {p.parent.name: json.loads(p.read_text())["status"] for p in out.glob("*/result.json")}


def test_same_runs_and_statuses_as_hilsim_campaign(hilsim_exe, tmp_path):
    seen = []
    got = hilsim.campaign.run(str(PLAN), str(tmp_path / "py"), jobs=2, progress=lambda d, f, t: seen.append((d, t)))
    assert (got.runs, got.done_before, got.missing, got.stopped) == (28, 0, 0, False)
    assert got.notes[0].startswith("28 runs, 0 done before, 28 to run, engine local, -j 2")
    assert seen and seen[-1] == (28, 28)
    p = subprocess.run([hilsim_exe, "campaign", "run", "-q", "-j", "2", "-o", str(tmp_path / "cli"), str(PLAN)],
                       capture_output=True, text=True)  # fmt: skip
    assert p.returncode in (0, 1), p.stderr
    assert (tmp_path / "py" / "runs.tsv").read_text() == (tmp_path / "cli" / "runs.tsv").read_text()
    py, cli = statuses(tmp_path / "py"), statuses(tmp_path / "cli")
    assert len(py) == 28 and py == cli


def test_a_second_call_resumes_and_another_plan_is_refused(tmp_path):
    out = str(tmp_path / "c")
    hilsim.campaign.run(str(PLAN), out, jobs=2)
    again = hilsim.campaign.run(str(PLAN), out, jobs=2)
    assert (again.done_before, again.missing) == (28, 0)
    other = tmp_path / "other.ini"
    other.write_text(PLAN.read_text().replace("seed = 7", "seed = 8").replace("../scenarios/", str(PLAN.parent.parent / "scenarios") + "/"))
    with pytest.raises(HilsimError, match="holds another campaign's runs.tsv"):
        hilsim.campaign.run(str(other), out)


def test_a_bad_plan_and_engine_are_named(tmp_path):
    with pytest.raises(HilsimError, match="nothere.ini"):
        hilsim.campaign.run(str(tmp_path / "nothere.ini"), str(tmp_path / "o"))
    with pytest.raises(HilsimError, match="engine 'make'"):
        hilsim.campaign.run(str(PLAN), str(tmp_path / "o"), engine="make")
