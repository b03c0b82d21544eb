"""Session: the in-process bench against independent runs of the same
plant and ECU (hilsim run + hilsim-ecu over UDP, simulate), and live faults
against closed forms."""

import subprocess

import numpy as np
import pytest

from conftest import free_udp_port
from hilsim import HilsimError, Motor, Session, simulate


def test_reference_ecu_gives_hilsim_run_and_hilsim_ecus_trace(hilsim_exe, hilsim_ecu_exe, tmp_path):
    # the same closed loop as two processes over lockstep UDP
    port = free_udp_port()
    out = tmp_path / "trace.csv"
    srv = subprocess.Popen([hilsim_exe, "run", "--link", f"udp:127.0.0.1:{port}", "--mode", "lockstep",
                            "-q", "--trace", str(out), "--exit-after-idle", "0.5"])  # fmt: skip
    subprocess.run([hilsim_ecu_exe, "--link", f"udp:127.0.0.1:{port}", "--setpoint", "0=3000",
                    "--duration", "0.2", "--stall-ms", "20", "--lockstep"], check=True, capture_output=True)  # fmt: skip
    assert srv.wait(10) == 0
    with Session(motor="re30-48v", ecu_args="--stall-ms 20") as hil:
        hil.ecu.setpoint(3000)
        hil.run(0.2)
        mine = hil.trace.to_csv()
    theirs = out.read_text().splitlines()
    # hilsim-ecu's last command (at its --duration) is duty 0; compare the rows before it
    n = len(theirs) - 2
    assert n > 150
    assert mine.splitlines()[:n] == theirs[:n]


def test_manual_duties_give_simulates_plant():
    with Session(motor="re30-48v", ecu="manual", period_us=100) as hil:
        hil.ecu.duty(0.7)  # the wire (and so the session) carries duties as f32
        hil.run(0.05)
        tr = hil.trace
    ref = simulate("re30-48v", float(np.float32(0.7)), 1e-4, 0.05 - 1e-4)
    assert np.array_equal(tr.omega_rad_s, ref.omega_rad_s)
    assert np.array_equal(tr.counts, ref.counts)


def test_locked_rotor_live_window():
    with Session(ecu="manual") as hil:
        hil.ecu.duty(0.5)
        hil.run(0.05)
        hil.inject("locked_rotor")
        hil.run(0.05)
        hil.clear("locked_rotor")
        hil.run(0.05)
        tr, (f,) = hil.trace, hil.faults()
    assert f.kind == "locked_rotor" and f.at_s == pytest.approx(0.05) and f.duration_s == pytest.approx(0.05)
    on = tr.faults & 1 == 1
    assert np.array_equal(np.nonzero(on)[0], np.arange(50, 100))  # rows t = 0.05 .. 0.099
    # the rotor is held from t_on: every later row in the window shows it still
    assert np.all(tr.omega_rad_s[51:100] == 0) and tr.omega_rad_s[49] > 100
    assert tr.omega_rad_s[-1] > 100  # released: it runs again


def test_resistance_scale_closed_form():
    # no inductance, no friction: omega_ss = (V - R tau_load / Kt) / Ke
    m = Motor.load("re30-48v").set(L_H=0.0, tau_coulomb_Nm=0.0)
    load = 0.02
    with Session(motor=m, ecu="manual") as hil:
        hil.ecu.duty(0.5)
        hil.set_load(load)
        hil.run(0.2)
        w1 = hil.state().omega_rad_s
        hil.inject("resistance_scale", factor=2.0, name="hot")
        hil.run(0.2)
        w2 = hil.state().omega_rad_s
    V, K = 0.5 * m.Vbat_V, m.Kt_Nm_per_A
    assert w1 == pytest.approx((V - m.R_ohm * load / K) / K, rel=1e-9)
    assert w2 == pytest.approx((V - 2 * m.R_ohm * load / K) / K, rel=1e-9)


def test_vbat_and_reply_drop():
    with Session(ecu="manual") as hil:
        hil.ecu.duty(1.0)
        hil.run(0.01)
        hil.set_vbat(24.0)
        hil.inject("reply_drop", p=1.0)
        hil.run(0.01)
        tr, c = hil.trace, hil.counts()
    assert np.all(tr.voltage_V[:10] == 48.0) and np.all(tr.voltage_V[11:] == 24.0)
    assert c["replies_dropped"] == 10


def test_reference_ecu_cuts_duty_on_a_stall():
    with Session(ecu_args="--stall-ms 20") as hil:
        hil.ecu.setpoint(3000)
        s = hil.run_until(lambda s: s.speed_rpm > 2900, timeout_s=0.5)
        assert s.t_s < 0.1 and s.setpoint_rpm == 3000
        hil.inject("locked_rotor")
        hil.run(0.1)
        assert hil.trace.duty[-1] < 0.05


def test_run_until_times_out_with_the_last_state():
    with Session() as hil:
        hil.ecu.setpoint(100)
        with pytest.raises(TimeoutError, match="last state"):
            hil.run_until(lambda s: s.speed_rpm > 5000, timeout_s=0.05)
        assert hil.t_s == pytest.approx(0.05)


def test_inject_errors_name_the_key_and_value():
    with Session() as hil:
        with pytest.raises(HilsimError, match=r"factor = 0: must be within"):
            hil.inject("resistance_scale", factor=0)
        # a thermal fault on a motor without a thermal model would do nothing
        with pytest.raises(HilsimError, match=r"cooling_loss: axis 0's motor has no \[thermal\] model"):
            hil.inject("cooling_loss", factor=3)
        with pytest.raises(HilsimError, match="unknown fault"):
            hil.inject("gremlins")
        with pytest.raises(HilsimError, match="not a key"):
            hil.inject("locked_rotor", factor=2)
        with pytest.raises(HilsimError, match="from inject to clear"):
            hil.inject("locked_rotor", at_s=0.1)
        with pytest.raises(HilsimError, match="no live fault"):
            hil.clear("locked_rotor")
        with pytest.raises(HilsimError, match="axis"):
            hil.inject("locked_rotor", axis=1)
    with pytest.raises(ValueError, match="mode"):
        Session(mode="turbo")


def test_free_run_on_the_wall_clock():
    with Session(mode="free-run", ecu_args="--stall-ms 20") as hil:
        hil.ecu.setpoint(3000)
        s = hil.run_until(lambda s: s.speed_rpm > 2900, timeout_s=2.0)
        assert s.t_s > 0
        hil.inject("locked_rotor")  # switched while the engine's thread runs
        hil.run(0.2)
        assert hil.state().omega_rad_s == 0
        summary = hil.stop()
    assert summary["steps"] > 100
    assert summary["faults"][0].kind == "locked_rotor"
