#!/usr/bin/python3
"""An independent reference for the thermal model coupled to the motor:
SciPy's solve_ivp (Radau, rtol 1e-11) on the continuous model, every
coefficient a function of the temperatures at every instant,

    L di/dt   = V - R(Tw) i - Ke(Th) w
    J dw/dt   = Kt(Th) i - b w - tau_load
    Cw dTw/dt = R(Tw) i^2 - (Tw - Th)/Rwh
    Ch dTh/dt = (Tw - Th)/Rwh - (Th - Ta)/Rha

with R(T) = R0 (1 + aR (T - Tref)), Kt(T) = Kt0 (1 + aK (T - Tref)), Ke
likewise, Cw = tau_winding/Rwh, Ch = tau_motor/Rha, against `hilsim sim`'s
trace (constant duty and load, from rest at the ambient; no Coulomb
friction, so no stick/slip events: the friction reference covers those).

Where hilsim differs, and so the bounds (given on the command line): it
holds R and Kt over a step and redoes its coefficients when either moves
1e-5 (relative; at 1e-4 the lag, one-sided while the motor warms, left
the winding 2.6e-4 of its rise cold); and it takes a step's losses from
the currents at the step's two ends (the mean square of a current linear
over the step), which misses the curvature of a fast current transient:
the start from rest, where the current is largest, leaves the winding
4.2e-4 of its rise off at 1 kHz (0.066 K, just after the start) and
2.8e-5 at 10 kHz; the speed 8.1e-5 and 1.1e-5 of its peak (measured on
this test's motor, docs/plant.md).

usage: thermal_reference.py MOTOR.ini TRACE.csv DUTY LOAD_NM REL_SPEED REL_RISE
  (exit 1 when the speed is more than REL_SPEED of its peak off, or the
  winding more than REL_RISE of its largest rise)
"""
import configparser
import sys

import numpy as np
from scipy.integrate import solve_ivp


def main():
    motor, trace = sys.argv[1], sys.argv[2]
    duty, load, rel_w, rel_t = (float(a) for a in sys.argv[3:7])
    c = configparser.ConfigParser(inline_comment_prefixes=(";",))
    c.read(motor)
    m, th = c["motor"], c["thermal"]
    R0, L, Kt0, Ke0 = (float(m[k]) for k in ("R_ohm", "L_H", "Kt_Nm_per_A", "Ke_V_s_per_rad"))
    V = duty * float(m["Vbat_V"])
    J, b = float(m["J_kg_m2"]), float(m.get("b_Nm_s_per_rad", "0"))
    assert float(m.get("tau_coulomb_Nm", "0")) == 0.0, "this reference has no Coulomb friction"
    Rwh, Rha = float(th["Rth_winding_housing_K_per_W"]), float(th["Rth_housing_ambient_K_per_W"])
    Cw, Ch = float(th["tau_winding_s"]) / Rwh, float(th["tau_motor_s"]) / Rha
    Ta = float(th.get("T_ambient_C", "25"))
    Tref = float(th.get("T_ref_C", "25"))
    aR = float(th.get("R_tempco_per_K", "0.0039"))
    aK = float(th.get("Kt_tempco_per_K", "0"))

    def f(t, x):
        i, w, Tw, Th = x
        R = R0 * (1 + aR * (Tw - Tref))
        k = 1 + aK * (Th - Tref)
        if L == 0:  # quasi-static: the current follows at once (its row stays 0)
            i = (V - Ke0 * k * w) / R
        return [0.0 if L == 0 else (V - R * i - Ke0 * k * w) / L,
                (Kt0 * k * i - b * w - load) / J,
                (R * i * i - (Tw - Th) / Rwh) / Cw,
                ((Tw - Th) / Rwh - (Th - Ta) / Rha) / Ch]

    rows = np.genfromtxt(trace, delimiter=",", names=True)
    t = rows["t_s"]
    sol = solve_ivp(f, (0.0, t[-1]), [0.0, 0.0, Ta, Ta], method="Radau", t_eval=t,
                    rtol=1e-11, atol=1e-12)
    if not sol.success:
        print("solve_ivp:", sol.message)
        return 1
    w_ref, Tw_ref = sol.y[1], sol.y[2]
    dw = np.max(np.abs(rows["omega_rad_s"] - w_ref))
    dT = np.max(np.abs(rows["winding_C"] - Tw_ref))
    w_peak, rise = np.max(np.abs(w_ref)), np.max(Tw_ref - Ta)
    ok = dw <= rel_w * w_peak and dT <= rel_t * rise
    print(f"speed {dw:.3g} rad/s off at most ({dw / w_peak:.2g} of its peak {w_peak:.1f}), "
          f"winding {dT:.3g} K off ({dT / rise:.2g} of its {rise:.1f} K rise)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
