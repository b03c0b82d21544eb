"""System identification from a trace: the library's least squares on the
exact discretised model (docs/identification.md)."""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass
from typing import Dict, Optional

import numpy as np

from ._lib import IDENT_NAMES, Err, HilsimError, IdentOpts, IdentResult, Log, MotorParams, check, part
from .motor import Motor
from .plant import Trace


@dataclass
class Estimate:
    """One parameter: its value and standard error, or why it is not
    determined (``how`` says estimated, fixed, assumed, ...)."""

    value: float
    se: float
    determined: bool
    how: str

    def __str__(self) -> str:
        if not self.determined:
            return "not determined"
        return f"{self.value:.6g} +- {self.se:.2g} ({self.how})"


@dataclass
class Identification:
    """Estimates by name (g, p, f and R, L, Kt, Ke, J, b, tau_c), the fit's
    NRMSE, and the notes on what was fixed, assumed or refused."""

    estimates: Dict[str, Estimate]
    individual: bool
    used_current: bool
    notes: str
    fit_nrmse: float
    rows: int
    _r: IdentResult
    _o: IdentOpts

    def __getitem__(self, name: str) -> Estimate:
        return self.estimates[name]

    def motor(self) -> Motor:
        """The motor config the estimates stand for (needs every individual
        parameter determined, and vbat and cpr given)."""
        p, e = MotorParams(), Err()
        check(part("ident").hs_ident_params(ctypes.byref(self._r), ctypes.byref(self._o), ctypes.byref(p), ctypes.byref(e)), e)
        return Motor(p, "identified")


def identify(
    trace: Trace,
    vbat: Optional[float] = None,
    cpr: Optional[int] = None,
    fix_R_ohm: Optional[float] = None,
    fix_L_H: Optional[float] = None,
    assume_b: float = 0.0,
    ignore_current: bool = False,
    angle: Optional[str] = None,
) -> Identification:
    """Fits R, L, Kt, Ke, J, b and tau_c to a trace.

    The voltage is ``duty * vbat`` when ``vbat`` is given, else the trace's
    ``voltage_V``. The angle is ``counts * 2 pi / cpr`` when ``cpr`` is given
    (what a bench logs), else ``theta_rad``; ``angle="theta_rad"`` fits the
    exact angle while ``cpr`` still sets the config's encoder
    (``motor()``), ``angle="counts"`` requires ``cpr``. The current is used when the
    trace has it, unless ``ignore_current``. ``fix_L_H`` gives L (a
    datasheet's, an LCR meter's): the fit takes its share off the voltage,
    which a log whose L/R is far below the sample time cannot tell from R. Raises HilsimError when the
    data cannot identify anything (no excitation, too short)."""
    made = getattr(trace, "cpr", None)
    if cpr and made and cpr != made:
        raise HilsimError(
            f"identify: cpr = {cpr}, but the trace's encoder has {made} counts a turn: "
            f"its angle would come out {made / cpr:g} times off (give cpr={made}, or none)"
        )
    if angle not in (None, "counts", "theta_rad"):
        raise HilsimError(f"identify: angle = {angle!r}: must be 'counts' or 'theta_rad'")
    if angle == "counts" and not cpr:
        raise HilsimError("identify: angle = 'counts' needs cpr (the counts per revolution after x4)")
    from_counts = bool(cpr) and angle != "theta_rad"
    t = np.ascontiguousarray(trace.t_s, dtype=np.float64)
    n = len(t)
    if n < 3:
        raise HilsimError(f"identify: {n} rows: too short")
    dt = (t[-1] - t[0]) / (n - 1)
    bad = np.nonzero(np.abs(np.diff(t) - dt) > 1e-6 * dt + 1e-9)[0]
    if len(bad):
        raise HilsimError(f"identify: t_s = {t[bad[0] + 1]:g}: the sample time must be uniform ({dt:g} s)")
    v = np.ascontiguousarray(trace.duty * vbat if vbat is not None else trace.voltage_V, dtype=np.float64)
    th = np.ascontiguousarray(
        trace.counts.astype(np.float64) * (2 * math.pi / cpr) if from_counts else trace.theta_rad,
        dtype=np.float64,
    )
    cur = None if ignore_current else np.ascontiguousarray(trace.current_A, dtype=np.float64)
    P = ctypes.POINTER(ctypes.c_double)
    log = Log(
        n=n,
        t_s=t.ctypes.data_as(P),
        voltage_V=v.ctypes.data_as(P),
        theta_rad=th.ctypes.data_as(P),
        current_A=cur.ctypes.data_as(P) if cur is not None else None,
        dt_s=dt,
        from_counts=from_counts,
    )
    o = IdentOpts(
        fix_R_ohm=fix_R_ohm or 0.0,
        assume_b=assume_b,
        vbat_V=vbat or 0.0,
        cpr=cpr or 0,
        first=0,
        count=0,
        fix_L=fix_L_H is not None,
        fix_L_H=fix_L_H or 0.0,
    )
    r, e = IdentResult(), Err()
    check(part("ident").hs_identify(ctypes.byref(log), ctypes.byref(o), ctypes.byref(r), ctypes.byref(e)), e)
    est = {}
    for name in IDENT_NAMES:
        x = getattr(r, name)
        est[name] = Estimate(x.value, x.se, bool(x.determined), (x.how or b"").decode())
    return Identification(est, bool(r.individual), bool(r.used_current), r.notes.decode(), r.fit_nrmse, r.rows, r, o)


__all__ = ["identify", "Identification", "Estimate"]
