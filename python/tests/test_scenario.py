"""Scenario from Python against `hilsim test` on the same files: the same
verdicts and, for lockstep runs (deterministic), the same figures."""

import re
import subprocess

import numpy as np
import pytest

from conftest import ROOT
from hilsim import HilsimError, Scenario

FILES = sorted((ROOT / "examples" / "scenarios").glob("*.ini"))


def hilsim_test(exe: str, path, tmp_path) -> dict:
    p = subprocess.run([exe, "test", "--no-plot", "-o", str(tmp_path / "out"), str(path)],
                       capture_output=True, text=True)  # fmt: skip
    out = {}
    for verdict, name, detail in re.findall(r"^\s+(PASS|FAIL) [^/\s]+/(\S+): (.*)$", p.stdout, re.M):
        out[name] = (verdict == "PASS", detail)
    assert out, p.stdout + p.stderr
    return out


@pytest.mark.parametrize("path", FILES, ids=[f.stem for f in FILES])
def test_same_verdicts_and_figures_as_hilsim_test(path, hilsim_exe, tmp_path):
    s = Scenario.load(path)
    r = s.run()
    assert r.ran, r.error
    ref = hilsim_test(hilsim_exe, path, tmp_path)
    got = {a.name: (a.passed, a.detail) for a in r.assertions}
    assert set(got) == set(ref) == set(s.assertion_names)
    if "realtime" in path.read_text():  # wall-clock timing: the figures differ run to run
        assert {k: v[0] for k, v in got.items()} == {k: v[0] for k, v in ref.items()}
    else:
        assert got == ref
    assert r.passed
    assert len(r.trace) == r.steps


def test_builtin_ecu_gives_the_reference_ecus_trace():
    # [ecu] kind = builtin is documented to give the same bytes as hilsim-ecu over UDP
    path = ROOT / "examples" / "scenarios" / "step-load.ini"
    a = Scenario.load(path).run()
    b = Scenario.load(path).run(ecu="builtin")
    assert np.array_equal(a.trace.omega_rad_s, b.trace.omega_rad_s)
    assert [x.detail for x in a.assertions] == [x.detail for x in b.assertions]


def test_failing_assertion_carries_its_figure(tmp_path):
    path = ROOT / "examples" / "scenarios" / "step-load.ini"
    r = Scenario.load(path, sets=["assert.overshoot.max_pct=0.01"]).run(ecu="builtin")
    assert not r.passed
    (f,) = r.failures()
    assert f.name == "overshoot" and "overshoot" in f.detail and "%" in f.detail
    assert "FAIL" in r.summary()
    # in process the clock is virtual: the host cannot be blamed
    assert r.verdict == "fail" and not r.inconclusive
    assert r.host["virtual_time"] and r.host["kept"] and r.host["why"] == ""


def test_errors_name_file_line_key_value(tmp_path):
    p = tmp_path / "bad.ini"
    p.write_text("[scenario]\nmotor = re30-48v\nduration_s = 0.1\nperiod_us = 1000\n"
                 "[fault f1]\ntype = resistance_scale\nat_s = 0.05\nfactor = 0\n")  # fmt: skip
    with pytest.raises(HilsimError) as e:
        Scenario.load(p)
    assert "bad.ini:8" in str(e.value) and "factor = 0" in str(e.value)
    with pytest.raises(HilsimError, match=r"--set"):
        Scenario.load(ROOT / "examples" / "scenarios" / "step-load.ini", sets=["scenario.nope=1"])
