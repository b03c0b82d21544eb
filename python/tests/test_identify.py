"""identify against the motor that made the data (the oracle: its
parameters, set by hand, not computed by the fit)."""

import numpy as np
import pytest

import hilsim
from hilsim import HilsimError, Motor, identify, simulate


def prbs_trace(m: Motor, seconds=2.0, dt=1e-4, seed=3):
    rng = np.random.default_rng(seed)
    n = int(round(seconds / dt)) + 1
    bits = np.repeat(rng.integers(0, 2, n // 100 + 1), 100)[:n]
    return simulate(m, 0.2 + 0.6 * bits.astype(float), dt, (n - 1) * dt)


def test_recovers_the_motor_from_counts_and_current():
    m = Motor.load("re30-48v")
    r = identify(prbs_trace(m), vbat=48, cpr=2000)
    assert r.individual and r.used_current
    assert r["R"].value == pytest.approx(m.R_ohm, rel=5e-3)
    assert r["Kt"].value == pytest.approx(m.Kt_Nm_per_A, rel=5e-3)
    assert r["J"].value == pytest.approx(m.J_kg_m2, rel=3e-2)
    assert r["L"].value == pytest.approx(m.L_H, rel=2e-2)
    assert all(r[k].se > 0 for k in ("R", "Kt", "J"))
    # 28 counts a step at 10 kHz and 2000 cpr: folded two rows into one, as the CLI folds
    assert "folded to one row in 2 (dt 0.0002 s)" in r.notes
    fitted = r.motor()
    assert (fitted.cpr, fitted.Vbat_V) == (2000, 48.0)


def test_L_at_a_fifth_of_a_sample_and_from_the_datasheet():
    # at 1 kHz the preset's L/R (209 us) is a fifth of a sample: the
    # equation-error fit alone called it not resolvable and put R 1.2 %
    # high; the output-error refinement sees L in the current's response to
    # the rotor's acceleration. Given L, the fit holds it
    m = Motor.load("re30-48v")
    tr = prbs_trace(m, dt=1e-3, seconds=6.0)
    r = identify(tr, vbat=48, cpr=2000)
    assert r["L"].determined and r["L"].value == pytest.approx(m.L_H, rel=1e-3)
    assert r["R"].value == pytest.approx(m.R_ohm, rel=1e-4)
    assert "refined by output error" in r.notes
    r = identify(tr, vbat=48, cpr=2000, fix_L_H=m.L_H)
    assert r["R"].value == pytest.approx(m.R_ohm, rel=2e-3)
    assert r["L"].determined and r["L"].value == m.L_H and r.motor().L_H == m.L_H


def test_without_current_only_the_lumped_figures():
    m = Motor.load("re30-48v").set(L_H=0.0, tau_coulomb_Nm=0.0)
    r = identify(prbs_trace(m), ignore_current=True)
    assert not r.individual and not r["R"].determined
    K, R, J = m.Kt_Nm_per_A, m.R_ohm, m.J_kg_m2
    assert r["g"].value == pytest.approx(K / (R * J), rel=1e-6)  # g = Kt/(R J)
    assert r["p"].value == pytest.approx(K * K / (R * J), rel=1e-6)  # p = Kt Ke/(R J)


def test_no_excitation_is_refused():
    with pytest.raises(HilsimError):
        identify(simulate("re30-48v", 0.0, 1e-4, 0.1), vbat=48)
    tr = simulate("re30-48v", 0.5, 1e-4, 0.1)
    with pytest.raises(HilsimError, match="too short"):
        identify(hilsim.Trace(tr.rows[:2]))


def test_a_cpr_that_contradicts_the_traces_own_is_refused():
    # docs/python.md's tour: a 1024-count motor simulated, identified from its counts
    m = hilsim.Motor.load("re30-48v")
    m.R_ohm = 3.0
    m.set(J_kg_m2=4e-6, cpr=1024)
    tr = hilsim.simulate(m, "0=1,0.05=0.5", dt_s=1e-4, duration_s=0.1)
    assert tr.cpr == 1024 and tr.axis(0).cpr == 1024
    with pytest.raises(hilsim.HilsimError, match=r"cpr = 2000, but the trace's encoder has 1024"):
        hilsim.identify(tr, vbat=48, cpr=2000)
    est = hilsim.identify(tr, vbat=48, cpr=1024)
    assert abs(est["Kt"].value / m.Kt_Nm_per_A - 1) < 0.01  # the truth the motor was made with
    assert abs(est["R"].value / m.R_ohm - 1) < 0.01


def test_a_config_from_the_exact_angle():
    # cpr for the config, the fit on theta_rad: no fold, no quantisation
    m = Motor.load("re30-48v")
    tr = prbs_trace(m, dt=1e-3, seconds=6.0)
    r = identify(tr, vbat=48, cpr=2000, angle="theta_rad")
    assert "folded" not in r.notes
    assert r["R"].value == pytest.approx(m.R_ohm, rel=1e-6)
    assert r.motor().cpr == 2000
    with pytest.raises(HilsimError, match="needs cpr"):
        identify(tr, vbat=48, angle="counts")
    with pytest.raises(HilsimError, match="must be 'counts' or 'theta_rad'"):
        identify(tr, vbat=48, cpr=2000, angle="degrees")
