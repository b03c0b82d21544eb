"""The plant: a bank of motor axes stepped from NumPy arrays, the offline
simulation of one axis, and the Trace both give."""

from __future__ import annotations

import ctypes
import io
import math
import os
from typing import Callable, Iterable, Optional, Sequence, Tuple, Union

import numpy as np

from ._lib import ROW_DTYPE, SAMPLE_DTYPE, AxisCounters, Err, Profile, check, lib
from .motor import Motor, as_motor

TWO_PI = 2.0 * math.pi

#: hilsim sim's columns, and a HIL session's (include/hilsim/trace.h).
SIM_COLUMNS = ("t_s", "duty", "voltage_V", "current_A", "torque_Nm", "omega_rad_s", "theta_rad", "counts")
HIL_COLUMNS = (
    "t_s",
    "axis",
    "duty",
    "voltage_V",
    "current_A",
    "torque_Nm",
    "omega_rad_s",
    "theta_rad",
    "counts",
    "cmd_seq",
    "status",
    "faults",
)


def solver_id(name: str) -> int:
    """A solver's number from its name (zoh, backward-euler, euler)."""
    out = ctypes.c_int()
    if lib.hs_solver_from_name(name.encode(), ctypes.byref(out)) != 0:
        from ._lib import HilsimError

        raise HilsimError(f"solver = {name!r}: expected zoh, backward-euler or euler")
    return out.value


def format_number(v: float) -> str:
    """A number as hilsim's CSV writer gives it: the fewest of 15, 16 or 17
    significant digits that read back to the same double (%.Ng)."""
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    for prec in (15, 16, 17):
        s = "%.*g" % (prec, v)
        if prec == 17 or float(s) == v:
            return s
    return s  # pragma: no cover


class Plant:
    """A bank of ``n_axes`` motor axes stepped together at a fixed ``dt_s``.

    >>> p = Plant("re30-48v", n_axes=1024, dt_s=1e-4)
    >>> duty = np.full(1024, 0.5)
    >>> s = p.step(duty)           # NumPy structured array, one record per axis
    >>> s["omega_rad_s"]           # speeds at the step's start, no copy per sample

    Each axis has its own parameters (``configure(axis, motor)``). ``step``
    writes the samples at the step's start into one preallocated array, so
    stepping a large bank from Python costs one call per step, not one per
    axis. ``load_Nm`` is the load torque at the output shaft per axis.
    """

    def __init__(
        self,
        motor: Union[Motor, str, Sequence[Union[Motor, str]]],
        n_axes: int = 1,
        dt_s: float = 1e-4,
        solver: str = "zoh",
        force: bool = False,
    ):
        self.n_axes = int(n_axes)
        self.dt_s = float(dt_s)
        self.solver = solver
        self._force = force
        self._p = ctypes.c_void_p()
        e = Err()
        check(lib.hs_plant_new(self.n_axes, ctypes.byref(self._p), ctypes.byref(e)), e)
        motors = list(motor) if isinstance(motor, (list, tuple)) else [motor] * self.n_axes
        if len(motors) != self.n_axes:
            raise ValueError(f"Plant: {len(motors)} motors for {self.n_axes} axes")
        self.motors = [as_motor(m) for m in motors]
        for a, m in enumerate(self.motors):
            self.configure(a, m)
        self._samples = np.zeros(self.n_axes, dtype=SAMPLE_DTYPE)
        self._samples_ptr = self._samples.ctypes.data
        self._zero_load = np.zeros(self.n_axes)
        self._zero_ptr = self._zero_load.ctypes.data
        self._cache = [(None, 0), (None, 0), (None, 0)]  # duty, load, out
        self._step = lib.hs_plant_step

    def configure(self, axis: int, motor: Union[Motor, str]) -> None:
        """Installs a motor on one axis, its state back to rest."""
        m = as_motor(motor)
        e = Err()
        check(
            lib.hs_plant_configure(
                self._p, axis, ctypes.byref(m._p), solver_id(self.solver), self.dt_s, self._force, ctypes.byref(e)
            ),
            e,
        )
        if hasattr(self, "motors"):
            self.motors[axis] = m

    def _arr(self, x, name: str) -> np.ndarray:
        a = np.asarray(x, dtype=np.float64)
        if a.shape == ():
            a = np.full(self.n_axes, float(a))
        a = np.ascontiguousarray(a)
        if a.shape != (self.n_axes,):
            raise ValueError(f"Plant.step: {name} has shape {a.shape}, the bank has {self.n_axes} axes")
        return a

    def _ptr(self, slot: int, x, name: str) -> int:
        """The data pointer of an input array. The array last seen in this
        slot is kept (so its memory stays put) and its pointer reused: a
        loop that steps with the same arrays pays the lookup once."""
        c = self._cache[slot]
        if x is c[0]:
            return c[1]
        a = self._arr(x, name)
        ptr = a.ctypes.data
        self._cache[slot] = (x if a is x else a, ptr)
        return ptr

    def step(self, duty, load_Nm=None, out: Optional[np.ndarray] = None) -> np.ndarray:
        """Steps every axis once with ``duty`` (an array of n_axes, or one
        number for all) and returns each axis's sample at the step's start
        (fields duty, voltage_V, current_A, torque_Nm, omega_rad_s,
        theta_rad, count). ``out`` may be given to receive them (an array of
        ``SAMPLE_DTYPE``); otherwise one array is reused for every call.
        Stepping with the same arrays again skips their checks (see _ptr):
        change their values in place, not their shape."""
        dp = self._ptr(0, duty, "duty")
        lp = self._zero_ptr if load_Nm is None else self._ptr(1, load_Nm, "load_Nm")
        if out is None:
            o, op = self._samples, self._samples_ptr
        elif out is self._cache[2][0]:
            o, op = out, self._cache[2][1]
        else:
            o = out
            if o.dtype != SAMPLE_DTYPE or o.shape != (self.n_axes,) or not o.flags.c_contiguous:
                raise ValueError("Plant.step: out must be a contiguous array of SAMPLE_DTYPE, one per axis")
            op = o.ctypes.data
            self._cache[2] = (o, op)
        self._step(self._p, dp, lp, op)
        return o

    def reset(self) -> None:
        """Every axis back to rest at angle 0; the step count to 0."""
        lib.hs_plant_reset(self._p)

    @property
    def steps(self) -> int:
        return lib.hs_plant_steps(self._p)

    def counters(self, axis: int = 0) -> dict:
        """What the plant corrected or flagged on an axis (nothing is silent)."""
        c = AxisCounters()
        lib.hs_plant_counters(self._p, axis, ctypes.byref(c))
        return {n: getattr(c, n) for n, _ in AxisCounters._fields_}

    def close(self) -> None:
        if self._p:
            lib.hs_plant_free(self._p)
            self._p = ctypes.c_void_p()

    def __del__(self):
        self.close()

    def __enter__(self) -> "Plant":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class Trace:
    """Columns of a run as NumPy arrays: ``t_s``, ``duty``, ``voltage_V``,
    ``current_A``, ``torque_Nm``, ``omega_rad_s``, ``theta_rad``, ``counts``,
    ``winding_C`` (NaN without a thermal model), ``current_sampled_A``
    (the current the ECU read, with a power stage resolving the PWM; NaN
    otherwise) and ``speed_rpm``; a
    session's trace also has ``cmd_seq``, ``status`` and
    ``faults`` (bit k: fault slot k active). A multi-axis trace shows axis 0;
    ``trace.axis(k)`` gives another. ``cpr`` is the encoder's counts a turn
    when the trace knows them (a ``simulate`` trace does), else None."""

    def __init__(
        self, rows: np.ndarray, columns: Tuple[str, ...] = SIM_COLUMNS, axis: int = 0, cpr: Optional[int] = None
    ):
        self._all = rows
        self.columns = columns
        self._axis = axis
        self.cpr = cpr
        self.rows = rows if "axis" not in rows.dtype.names else rows[rows["axis"] == axis]

    def axis(self, k: int) -> "Trace":
        return Trace(self._all, self.columns, k, self.cpr)

    def __len__(self) -> int:
        return len(self.rows)

    def __getattr__(self, name: str) -> np.ndarray:
        rows = self.__dict__.get("rows")
        if rows is None:
            raise AttributeError(name)
        if name == "speed_rpm":
            return rows["omega_rad_s"] * (60.0 / TWO_PI)
        key = "count" if name == "counts" else name
        if key in rows.dtype.names:
            return rows[key]
        raise AttributeError(f"Trace has no column {name!r} (columns: {', '.join(self.columns)}, speed_rpm)")

    def to_csv(self, path: Union[str, os.PathLike, None] = None) -> Optional[str]:
        """Writes the trace as hilsim writes it (same header, same number
        format): to ``path``, or returned as a string when path is None."""
        hil = "axis" in self._all.dtype.names  # a session's: every axis, as hilsim run writes it
        cols = HIL_COLUMNS if hil else SIM_COLUMNS
        rows = self._all if hil else self.rows
        for extra in ("winding_C", "current_sampled_A"):  # a thermal model, a PWM-resolving stage
            if extra in rows.dtype.names and np.isfinite(rows[extra]).any():
                cols = cols + (extra,)  # as hilsim writes it
        buf = io.StringIO()
        buf.write(",".join(cols) + "\n")
        data = [rows["count" if c == "counts" else c] for c in cols]
        ints = [np.issubdtype(d.dtype, np.integer) for d in data]
        lists = [d.tolist() for d in data]
        # t = n dt to 15 digits (0.009, not 0.009000000000000001), as hilsim writes it
        fmt = [str if isint else format_number for isint in ints]
        fmt[0] = lambda v: "%.15g" % v
        for i in range(len(rows)):
            buf.write(",".join(f(col[i]) for f, col in zip(fmt, lists)) + "\n")
        if path is None:
            return buf.getvalue()
        with open(path, "w") as f:
            f.write(buf.getvalue())
        return None

    def plot(self, path: Union[str, os.PathLike, None] = None, title: str = ""):
        """Speed, duty and current against time (needs matplotlib: Debian's
        python3-matplotlib). Saves to ``path`` if given; returns the figure."""
        try:
            import matplotlib

            if path is not None:
                matplotlib.use("Agg")
            import matplotlib.pyplot as plt
        except ImportError as ex:
            raise ImportError("Trace.plot needs matplotlib (apt-get install python3-matplotlib)") from ex
        fig, ax = plt.subplots(3, 1, sharex=True, figsize=(8, 6))
        ax[0].plot(self.t_s, self.speed_rpm)
        ax[0].set_ylabel("speed [rpm]")
        ax[1].plot(self.t_s, self.duty)
        ax[1].set_ylabel("duty")
        ax[2].plot(self.t_s, self.current_A)
        ax[2].set_ylabel("current [A]")
        ax[2].set_xlabel("t [s]")
        if title:
            fig.suptitle(title)
        if path is not None:
            fig.savefig(path)
        return fig

    def __repr__(self) -> str:
        if not len(self):
            return "Trace(empty)"
        return f"Trace({len(self)} rows, t = {self.t_s[0]:g} .. {self.t_s[-1]:g} s)"


DutyProfile = Union[float, str, Callable[[float], float], Iterable[Tuple[float, float]], np.ndarray]


def _duty_array(profile: DutyProfile, n: int, dt_s: float) -> np.ndarray:
    t = np.arange(n) * dt_s
    if isinstance(profile, (int, float)):
        return np.full(n, float(profile))
    if isinstance(profile, np.ndarray) and profile.ndim == 1 and profile.dtype.kind == "f":
        if len(profile) < n:
            raise ValueError(f"simulate: {len(profile)} duties for {n} steps")
        return np.ascontiguousarray(profile[:n], dtype=np.float64)
    if callable(profile):
        return np.array([float(profile(x)) for x in t])
    if not isinstance(profile, str):  # (t, duty) points, held piecewise constant
        pts = list(profile)
        profile = ",".join(f"{format_number(float(a))}={format_number(float(b))}" for a, b in pts)
    prof, e = Profile(), Err()
    check(lib.hs_profile_parse(profile.encode(), ctypes.byref(prof), ctypes.byref(e)), e)
    try:
        cur = ctypes.c_size_t(0)
        return np.array([lib.hs_profile_at(ctypes.byref(prof), ctypes.byref(cur), x) for x in t])
    finally:
        lib.hs_profile_free(ctypes.byref(prof))


def simulate(
    motor: Union[Motor, str],
    duty_profile: DutyProfile = 1.0,
    dt_s: float = 1e-4,
    duration_s: float = 0.1,
    load_Nm: float = 0.0,
    solver: str = "zoh",
) -> Trace:
    """Simulates one axis offline from rest, as ``hilsim sim`` does: rows for
    t = 0 .. duration inclusive, each the state at t with that row's duty
    applied over [t, t + dt).

    ``duty_profile`` is a number, a function of t, a list of (t, duty)
    points held piecewise constant (0 before the first), a profile string
    as the scenarios write it ("0=0,0.1=0.5,0.2~1": ~ ramps), or an array
    of one duty per step."""
    m = as_motor(motor)
    n = int(round(duration_s / dt_s)) + 1
    duty = _duty_array(duty_profile, n, dt_s)
    rows = np.zeros(n, dtype=SAMPLE_DTYPE)
    t = np.arange(n) * dt_s
    with Plant(m, 1, dt_s, solver) as p:
        d = np.zeros(1)
        ld = np.full(1, float(load_Nm))
        for k in range(n):
            d[0] = duty[k]
            lib.hs_plant_step(p._p, d.ctypes.data, ld.ctypes.data, rows[k : k + 1].ctypes.data)
    out = np.zeros(n, dtype=[("t_s", "f8")] + [(nm, SAMPLE_DTYPE.fields[nm][0]) for nm in SAMPLE_DTYPE.names])
    out["t_s"] = t
    for nm in SAMPLE_DTYPE.names:
        out[nm] = rows[nm]
    return Trace(out, SIM_COLUMNS, cpr=m.cpr)


def rows_to_array(ptr, n: int) -> np.ndarray:
    """A copy (one memcpy) of n C trace rows as a NumPy structured array."""
    if n == 0:
        return np.zeros(0, dtype=ROW_DTYPE)
    buf = (ctypes.c_char * (n * ROW_DTYPE.itemsize)).from_address(ctypes.addressof(ptr.contents))
    return np.frombuffer(buf, dtype=ROW_DTYPE).copy()


__all__ = ["Plant", "Trace", "simulate", "SAMPLE_DTYPE", "format_number"]
