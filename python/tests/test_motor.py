"""Motor: presets, files, keys set through the loader's rules."""

import pytest

import hilsim
from hilsim import HilsimError, Motor


def test_preset_matches_its_ini_text(tmp_path):
    m = Motor.load("re30-48v")
    # the preset's own file (presets/re30-48v.ini) read as a config file
    from conftest import ROOT

    f = Motor.load(str(ROOT / "presets" / "re30-48v.ini"))
    assert m.as_dict() == f.as_dict()
    assert m.R_ohm == 2.45 and m.cpr == 2000 and m.duty_mode == "unipolar"


def test_set_key_uses_the_loader_ranges():
    m = Motor.load("re30-48v")
    m.R_ohm = 3.5
    assert m.R_ohm == 3.5
    m.set(cpr=1024, duty_mode="bipolar")
    assert (m.cpr, m.duty_mode) == (1024, "bipolar")
    with pytest.raises(HilsimError, match=r"R_ohm.*-1"):
        m.R_ohm = -1.0
    with pytest.raises(AttributeError, match="no key 'R'"):
        m.R = 1.0


def test_file_errors_name_file_line_key_value(tmp_path):
    p = tmp_path / "bad.ini"
    p.write_text("[motor]\nR_ohm = 2.45\nL_H = 1e-4\nKt_Nm_per_A = 0.05\nKe_V_s_per_rad = 0.05\n"
                 "Vbat_V = 48\nJ_kg_m2 = -3\n[encoder]\ncpr = 2000\n")  # fmt: skip
    with pytest.raises(HilsimError) as e:
        Motor.load(str(p))
    msg = str(e.value)
    assert "bad.ini:7" in msg and "J_kg_m2" in msg and "-3" in msg


def test_closed_form_figures():
    m = Motor.load("re30-48v")
    assert m.stall_current_A == pytest.approx(48 / 2.45, rel=1e-12)
    assert "re30-48v" in hilsim.presets()


def test_power_stage_keys_by_name_and_in_a_plant():
    # the [driver] keys read as names, set through the loader's rules (the
    # power stage first: its other keys are refused while it is off)
    m = Motor.load("re30-48v")
    assert (m.drive, m.zero_duty, m.resolve) == ("ideal", "brake", "average")
    with pytest.raises(HilsimError, match="the power stage is off"):
        m.pwm_hz = 20000.0
    m.set(drive="sign-magnitude", current_limit_A=2.0)
    assert m.drive == "sign-magnitude" and m.current_limit_A == 2.0
    with pytest.raises(HilsimError, match="must be ideal, sign-magnitude or locked-antiphase"):
        m.drive = "half-bridge"
    # a held rotor at full duty: the limit holds 2 A exactly (V/R would be
    # 19.6 A), and every step counts
    p = hilsim.Plant(m, dt_s=1e-3)
    for _ in range(5):
        s = p.step(1.0)
    assert s["current_A"][0] == 2.0  # the state as the 5th step began: at the limit
    assert p.counters()["current_limited"] == 5


def test_a_path_given_to_the_constructor_fails_at_once_naming_load():
    with pytest.raises(TypeError, match=r"Motor\.load\('re30-48v'\)"):
        Motor("re30-48v")
    with pytest.raises(TypeError, match="not int"):
        Motor(3)
