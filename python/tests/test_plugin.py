"""The pytest plugin as a user meets it: installed (the pytest11 entry
point), its fixtures, options, markers and INI scenario items, run by
pytest's own pytester."""

import subprocess
import xml.etree.ElementTree as ET
from importlib.metadata import entry_points

from conftest import ROOT

SCENARIOS = ROOT / "examples" / "scenarios"


def test_registered_through_the_entry_point():
    eps = [e for e in entry_points(group="pytest11") if e.name == "hilsim"]
    assert eps, "hilsim is not installed: pip install ./python (make test does it in a venv)"
    assert eps[0].value == "hilsim.pytest_plugin"


def test_the_issue_example_passes(pytester):
    pytester.makepyfile(
        """
        import pytest

        @pytest.mark.hilsim(ecu_args="--stall-ms 20")
        def test_stall_cuts_duty(hil):
            hil.ecu.setpoint(3000)
            hil.run_until(lambda s: s.speed_rpm > 2900, timeout_s=0.5)
            hil.inject("locked_rotor")
            hil.run(0.1)
            assert hil.trace.duty[-1] < 0.05

        def test_fresh_state(hil):
            assert hil.t_s == 0 and len(hil.trace) == 0

        @pytest.mark.parametrize("hilsim_motor", ["re30-48v"], indirect=True)
        def test_motor_param(hil, hilsim_motor):
            assert hil.motor.name == "re30-48v"
        """
    )
    r = pytester.runpytest("-p", "no:cacheprovider")
    r.assert_outcomes(passed=3)


def test_realtime_fixture_is_marked_slow(pytester):
    pytester.makepyfile(
        """
        def test_rt(hil_realtime):
            hil_realtime.run(0.05)
            assert hil_realtime.mode == "free-run"
        """
    )
    pytester.runpytest("-m", "not slow").assert_outcomes(deselected=1)
    pytester.runpytest("-m", "slow").assert_outcomes(passed=1)


def test_record_keeps_failing_sessions_for_replay(pytester, hilsim_exe, tmp_path):
    rec = tmp_path / "rec"
    pytester.makepyfile(
        f"""
        def test_fails(hil):
            hil.ecu.setpoint(3000)
            hil.run(0.05)
            hil.inject("reply_drop", p=0.5)
            hil.run(0.05)
            hil.trace.to_csv({str(tmp_path / "session.csv")!r})
            assert hil.trace.speed_rpm[-1] > 1e6, "too slow"

        def test_passes(hil):
            hil.run(0.01)
        """
    )
    r = pytester.runpytest("--hilsim-record", str(rec))
    r.assert_outcomes(passed=1, failed=1)
    kept = sorted(rec.iterdir())
    assert [p.name for p in kept] == ["test_record_keeps_failing_sessions_for_replay.py_test_fails.rec"]
    r.stdout.fnmatch_lines([f"*replay with: hilsim replay {kept[0]}*"])
    # the record (version 3) carries the commands and the live fault as the
    # cycle applied it: the replay is the session's trace byte for byte,
    # the fault column included
    assert "ctl,50,fault_on," in kept[0].read_text()
    out = tmp_path / "replay.csv"
    subprocess.run([hilsim_exe, "replay", str(kept[0]), "-o", str(out)], check=True, capture_output=True)
    assert out.read_text() == (tmp_path / "session.csv").read_text()


def test_options_reach_the_session(pytester):
    pytester.makepyfile(
        """
        def test_period(hil):
            assert hil.period_s == 0.0005
        """
    )
    pytester.runpytest("--hilsim-period-us", "500").assert_outcomes(passed=1)


def test_ini_scenarios_are_items(pytester, tmp_path):
    xml = tmp_path / "junit.xml"
    r = pytester.runpytest_subprocess(str(SCENARIOS), f"--junitxml={xml}", "-n", "2")
    r.assert_outcomes(passed=len(list(SCENARIOS.glob("*.ini"))))
    cases = ET.parse(xml).getroot().iter("testcase")
    assert sorted(c.get("name") for c in cases) == sorted(p.stem for p in SCENARIOS.glob("*.ini"))


def test_a_failing_scenario_shows_its_figures(pytester):
    text = (SCENARIOS / "step-load.ini").read_text().replace("max_pct = 5", "max_pct = 0.01")
    pytester.makefile(".ini", strict=text)
    r = pytester.runpytest("--hilsim-ecu", "builtin")
    r.assert_outcomes(failed=1)
    r.stdout.fnmatch_lines(["*FAIL*overshoot*%*(limit 0.01 %)*"])
