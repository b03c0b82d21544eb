"""simulate and Plant against closed forms and against `hilsim sim`."""

import math
import subprocess

import numpy as np
import pytest

import hilsim
from hilsim import Motor, Plant, simulate

from conftest import ROOT


def first_order_motor(b=0.0) -> Motor:
    # no inductance, no dry friction: a first-order speed response
    return Motor.load("re30-48v").set(L_H=0.0, tau_coulomb_Nm=0.0, b_Nm_s_per_rad=b)


@pytest.mark.parametrize("b", [0.0, 2e-6])
@pytest.mark.parametrize("dt", [1e-4, 1e-3])
def test_step_response_is_the_closed_form(b, dt):
    m = first_order_motor(b)
    d = 0.6
    tr = simulate(m, d, dt_s=dt, duration_s=0.1)
    R, K, J, V = m.R_ohm, m.Kt_Nm_per_A, m.J_kg_m2, d * m.Vbat_V
    # J dw/dt = K (V - K w)/R - b w  ->  w(t) = w_ss (1 - exp(-t/tau))
    den = K * K / R + b
    w_ss, tau = (K * V / R) / den, J / den
    w = w_ss * (1 - np.exp(-tr.t_s / tau))
    np.testing.assert_allclose(tr.omega_rad_s, w, rtol=1e-9, atol=1e-9 * w_ss)
    np.testing.assert_allclose(tr.current_A[1:], (V - K * w[1:]) / R, rtol=1e-8, atol=1e-9)
    # the angle is the integral of the speed, and the counts its whole clicks
    th = w_ss * (tr.t_s - tau * (1 - np.exp(-tr.t_s / tau)))
    np.testing.assert_allclose(tr.theta_rad, th, rtol=1e-9, atol=1e-12)
    assert np.array_equal(tr.counts, np.floor(tr.theta_rad * m.cpr / (2 * math.pi)).astype(np.int64))


def test_profile_forms_agree():
    m = Motor.load("re30-48v")
    a = simulate(m, "0=1,0.01=0.5", 1e-4, 0.02)
    b = simulate(m, [(0, 1.0), (0.01, 0.5)], 1e-4, 0.02)
    c = simulate(m, lambda t: 1.0 if t < 0.01 - 1e-9 else 0.5, 1e-4, 0.02)
    for x in (b, c):
        assert np.array_equal(a.omega_rad_s, x.omega_rad_s)


def test_to_csv_is_hilsim_sim_byte_for_byte(hilsim_exe, tmp_path):
    duty = tmp_path / "duty.csv"
    duty.write_text("t_s,duty\n0,1\n0.013,0.25\n0.02,0.8\n")
    out = tmp_path / "sim.csv"
    subprocess.run([hilsim_exe, "sim", "--motor", "re30-48v", "--dt", "1e-4", "-T", "0.03",
                    "--duty-file", str(duty), "--load-torque", "0.01", "-o", str(out), "-q"],
                   check=True)  # fmt: skip
    tr = simulate("re30-48v", [(0, 1), (0.013, 0.25), (0.02, 0.8)], 1e-4, 0.03, load_Nm=0.01)
    assert tr.to_csv() == out.read_text()


def test_plant_bank_steps_each_axis_as_alone():
    motors = [Motor.load("re30-48v").set(R_ohm=r) for r in (2.0, 2.45, 3.0)]
    p = Plant(motors, n_axes=3, dt_s=1e-4)
    duty = np.array([0.3, 0.6, 0.9])
    got = np.array([p.step(duty)["omega_rad_s"].copy() for _ in range(200)])
    for a, m in enumerate(motors):
        alone = simulate(m, float(duty[a]), 1e-4, 0.0199)
        assert np.array_equal(got[:, a], alone.omega_rad_s)
    assert p.steps == 200
    assert p.counters(0)["duty_clamped"] == 0
    p.step(np.array([2.0, 0.5, -1.0]))
    assert p.counters(0)["duty_clamped"] == 1 and p.counters(2)["duty_clamped"] == 1


def test_plant_checks_shapes():
    p = Plant("re30-48v", n_axes=4)
    with pytest.raises(ValueError, match="shape"):
        p.step(np.zeros(3))
    p.step(0.5)  # one number for every axis


def test_trace_columns():
    tr = simulate("re30-48v", 1.0, 1e-4, 0.01)
    assert len(tr) == 101
    np.testing.assert_allclose(tr.speed_rpm, tr.omega_rad_s * 60 / (2 * math.pi))
    with pytest.raises(AttributeError, match="no column"):
        tr.nope
    with pytest.raises(hilsim.HilsimError, match="solver"):
        simulate("re30-48v", 1.0, 1e-4, 0.01, solver="rk4")


def test_plot_draws_the_trace(tmp_path):
    import numpy as np

    tr = simulate("re30-48v", "0=1,0.02=0.5", 1e-4, 0.05)
    png = tmp_path / "sim.png"
    fig = tr.plot(png, title="a step")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    speed, duty, current = (ax.lines[0] for ax in fig.axes)
    assert np.array_equal(speed.get_ydata(), tr.speed_rpm)
    assert np.array_equal(duty.get_ydata(), tr.duty)
    assert np.array_equal(current.get_xdata(), tr.t_s)


def test_thermal_motor_to_csv_is_hilsim_sim_byte_for_byte(hilsim_exe, tmp_path):
    """The thermal preset: the winding_C column, as hilsim sim writes it."""
    out = tmp_path / "sim.csv"
    subprocess.run([hilsim_exe, "sim", "--motor", "re30-48v-thermal", "--dt", "1e-3", "-T", "2",
                    "--duty", "0.6", "--load-torque", "0.1", "-o", str(out), "-q"],
                   check=True)  # fmt: skip
    tr = simulate("re30-48v-thermal", 0.6, 1e-3, 2.0, load_Nm=0.1)
    assert out.read_text().splitlines()[0].endswith(",counts,winding_C")
    assert tr.winding_C[-1] > tr.winding_C[0] + 1.0  # it warms
    assert tr.to_csv() == out.read_text()


# the identification round trip's small 12 V motor (L/R = 75 us) with a
# power stage resolving the PWM
SWITCHING_DRIVER = "\n[driver]\ndrive = sign-magnitude\npwm_hz = 20000\nresolve = switching\nsample_point = 0.5\n"


def test_switching_stage_to_csv_is_hilsim_sim_byte_for_byte(hilsim_exe, tmp_path):
    """A power stage resolving the PWM: the current_sampled_A column (what
    the ECU read, at the period's centre), as hilsim sim writes it."""
    ini, out = tmp_path / "sw.ini", tmp_path / "sim.csv"
    ini.write_text((ROOT / "tests" / "ident" / "small-12v.ini").read_text() + SWITCHING_DRIVER)
    subprocess.run([hilsim_exe, "sim", "--motor", str(ini), "--dt", "1e-3", "-T", "0.2",
                    "--duty", "0.4", "-o", str(out), "-q"], check=True)  # fmt: skip
    tr = simulate(Motor.load(str(ini)), 0.4, 1e-3, 0.2)
    assert out.read_text().splitlines()[0].endswith(",counts,current_sampled_A")
    assert tr.to_csv() == out.read_text()
    # the centre of an off-on-off period is its on interval's middle: the
    # sample sits between the period's start and its peak, above the start
    assert np.isnan(tr.current_sampled_A[0]) or tr.current_sampled_A[0] == 0.0
    assert (tr.current_sampled_A[1:] > tr.current_A[1:]).all()
