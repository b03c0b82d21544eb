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
