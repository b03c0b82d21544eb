"""A small test suite for the reference ECU (hilsim-ecu's control law), in
the style a test engineer writes: the `hil` fixture of hilsim's pytest
plugin gives each test a fresh lockstep bench.

    pytest examples/python                      # needs: pip install ./python
    pytest examples/python --hilsim-record out  # keep failing sessions

The limits are the requirements a speed loop of this kind is written
against; the figures come from the trace.
"""

import numpy as np
import pytest

SETPOINT_RPM = 3000


def settle_time_s(t, rpm, target, band=0.02):
    """The last time the speed was outside +-band of target (0 if never)."""
    out = np.nonzero(np.abs(rpm - target) > band * target)[0]
    return float(t[out[-1]]) if len(out) else 0.0


@pytest.mark.hilsim(ecu_args="--stall-ms 20")
def test_step_response(hil):
    hil.ecu.setpoint(SETPOINT_RPM)
    hil.run(0.2)
    tr = hil.trace
    overshoot_pct = 100 * (tr.speed_rpm.max() - SETPOINT_RPM) / SETPOINT_RPM
    assert overshoot_pct < 5, f"overshoot {overshoot_pct:.2f} %"
    assert settle_time_s(tr.t_s, tr.speed_rpm, SETPOINT_RPM) < 0.05
    assert abs(tr.speed_rpm[-1] - SETPOINT_RPM) < 0.01 * SETPOINT_RPM


@pytest.mark.hilsim(ecu_args="--stall-ms 20")
def test_stall_cuts_duty(hil):
    hil.ecu.setpoint(SETPOINT_RPM)
    hil.run_until(lambda s: s.speed_rpm > 0.97 * SETPOINT_RPM, timeout_s=0.5)
    t_fault = hil.t_s
    hil.inject("locked_rotor")
    hil.run(0.1)
    tr = hil.trace
    after = tr.t_s >= t_fault + 0.05  # within 50 ms of the stall ...
    assert np.all(tr.duty[after] < 0.05), "duty not cut within 50 ms of a locked rotor"
    assert np.all(np.abs(tr.current_A) < 20)  # ... and never above the stall current


@pytest.mark.parametrize("loss", [0.05, 0.2])
def test_packet_loss_keeps_the_speed(hil, loss):
    hil.ecu.setpoint(SETPOINT_RPM)
    hil.run(0.1)
    hil.inject("reply_drop", p=loss)
    hil.run(0.2)
    tr = hil.trace
    late = tr.t_s > 0.15
    err = np.abs(tr.speed_rpm[late] - SETPOINT_RPM) / SETPOINT_RPM
    assert err.max() < 0.02, f"{100 * err.max():.2f} % off the setpoint with {loss:.0%} of replies lost"
    assert hil.counts()["replies_dropped"] > 0


@pytest.mark.parametrize("r_factor", [0.8, 1.0, 1.25])
@pytest.mark.parametrize("load_Nm", [0.0, 0.02])
def test_tolerance_sweep(hil, r_factor, load_Nm):
    """The loop holds its setpoint over the winding's tolerance and a load."""
    hil.ecu.setpoint(SETPOINT_RPM)
    if r_factor != 1.0:
        hil.inject("resistance_scale", factor=r_factor)
    hil.set_load(load_Nm)
    hil.run(0.3)
    tr = hil.trace
    sse_pct = 100 * abs(tr.speed_rpm[-50:].mean() - SETPOINT_RPM) / SETPOINT_RPM
    assert sse_pct < 1, f"steady-state error {sse_pct:.3f} %"
