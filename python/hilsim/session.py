"""A HIL bench for one test: the plant, the ECU and live faults in this
process, through the library's ``hs_session`` (include/hilsim/session.h)."""

from __future__ import annotations

import ctypes
import math
import time
from dataclasses import dataclass
from typing import Callable, Dict, List, Optional, Sequence, Union


from ._lib import Err, FaultStats, HilCounts, HilsimError, SessionCfg, TraceRow, check, lib, strings
from .motor import Motor, as_motor
from .plant import HIL_COLUMNS, TWO_PI, Trace, rows_to_array, solver_id

MODES = ("lockstep", "free-run")


@dataclass
class State:
    """One axis at the start of the newest step: what the predicate of
    :meth:`Session.run_until` sees."""

    t_s: float
    axis: int
    duty: float
    voltage_V: float
    current_A: float
    torque_Nm: float
    omega_rad_s: float
    theta_rad: float
    counts: int
    cmd_seq: int
    status: int
    faults: int
    setpoint_rpm: float

    @property
    def speed_rpm(self) -> float:
        return self.omega_rad_s * 60.0 / TWO_PI


@dataclass
class FaultWindow:
    """A fault's slot: its kind, axis and window [at_s, at_s + duration_s)
    in plant time (duration inf while it is on)."""

    name: str
    kind: str
    axis: int
    at_s: float
    duration_s: float
    bit: int

    @property
    def active(self) -> bool:
        return math.isinf(self.duration_s)


class ReferenceEcu:
    """hilsim-ecu's control law in process, the same sequence as over
    lockstep UDP. ``setpoint(rpm)`` changes its target from the next step."""

    def __init__(self, session: "Session"):
        self._s = session

    def setpoint(self, rpm: float) -> None:
        lib.hs_session_set_setpoint(self._s._h, float(rpm))

    @property
    def setpoint_rpm(self) -> float:
        return lib.hs_session_setpoint(self._s._h)


class ManualEcu:
    """Your own commands: ``duty(d, axis=0)`` holds a duty from the next step."""

    def __init__(self, session: "Session"):
        self._s = session

    def duty(self, value: Union[float, Sequence[float]], axis: int = 0) -> None:
        if isinstance(value, (int, float)):
            lib.hs_session_set_duty(self._s._h, axis, float(value))
        else:
            for a, v in enumerate(value):
                lib.hs_session_set_duty(self._s._h, a, float(v))

    def setpoint(self, rpm: float) -> None:
        raise HilsimError("Session(ecu='manual'): there is no control law to give a setpoint; use ecu.duty()")


class Session:
    """A HIL session for a test: plant, ECU and faults, in lockstep or free-run.

    >>> with Session(motor="re30-48v", mode="lockstep", period_us=1000) as hil:
    ...     hil.ecu.setpoint(3000)
    ...     hil.run_until(lambda s: s.speed_rpm > 2900, timeout_s=0.5)
    ...     hil.inject("locked_rotor")
    ...     hil.run(0.1)
    ...     assert hil.trace.duty[-1] < 0.05

    ``mode="lockstep"``: each step is one command, one plant step and one
    reply, made when you call :meth:`run`, as fast as the machine goes
    (plant time, not wall time). ``mode="free-run"``: the session runs on
    the real-time engine's thread at ``period_us`` on the wall clock from
    the moment it is made; :meth:`run` waits, :meth:`inject` switches while
    it runs (through a lock-free queue to the cycle).

    ``ecu="reference"`` runs hilsim-ecu's control law (``ecu_args`` are its
    flags, as ``"--kp 5e-4 --stall-ms 80"``); ``ecu="manual"`` takes your
    duties (``hil.ecu.duty(0.5)``).

    Faults are the scenario kinds (``hilsim test --list``) with their keys
    as keyword arguments: ``inject("resistance_scale", factor=2)``,
    ``inject("reply_drop", p=0.2, name="loss")``, ``clear("loss")``.
    ``record`` keeps the commands in a file ``hilsim replay`` reads.
    """

    def __init__(
        self,
        motor: Union[Motor, str] = "re30-48v",
        mode: str = "lockstep",
        period_us: float = 1000.0,
        axes: int = 1,
        solver: str = "zoh",
        seed: int = 1,
        ecu: str = "reference",
        ecu_args: str = "",
        priority: int = 0,
        record: Optional[str] = None,
    ):
        if mode not in MODES:
            raise ValueError(f"Session: mode = {mode!r}: expected one of {MODES}")
        if ecu not in ("reference", "manual"):
            raise ValueError(f"Session: ecu = {ecu!r}: expected 'reference' or 'manual'")
        self.motor = as_motor(motor)
        self.mode = mode
        self.period_s = float(period_us) / 1e6  # 100 us -> 1e-4 exactly (100 * 1e-6 is not)
        self.axes = int(axes)
        self.record = record
        self._h = ctypes.c_void_p()
        cfg = SessionCfg()
        lib.hs_session_cfg_defaults(ctypes.byref(cfg))
        cfg.motor = self.motor._p
        cfg.n_axes = self.axes
        cfg.period_s = self.period_s
        cfg.solver = solver_id(solver)
        cfg.seed = seed
        cfg.ecu = 0 if ecu == "reference" else 1
        self._args = ecu_args.encode()
        cfg.ecu_args = self._args
        cfg.realtime = mode == "free-run"
        cfg.priority = priority
        self._rec = record.encode() if record else None
        cfg.record = self._rec
        e = Err()
        check(lib.hs_session_new(ctypes.byref(cfg), ctypes.byref(self._h), ctypes.byref(e)), e)
        self.ecu: Union[ReferenceEcu, ManualEcu] = ReferenceEcu(self) if ecu == "reference" else ManualEcu(self)
        self.summary: Optional[Dict[str, object]] = None
        self._started = False
        if cfg.realtime:
            check(lib.hs_session_start(self._h, ctypes.byref(e)), e)
            self._started = True

    # ---- running ----

    @property
    def t_s(self) -> float:
        """Plant time now."""
        return lib.hs_session_time_s(self._h)

    def run_steps(self, n: int) -> None:
        """Lockstep: n more steps now."""
        e = Err()
        check(lib.hs_session_run(self._h, int(n), ctypes.byref(e)), e)

    def run(self, seconds: float) -> None:
        """Runs for ``seconds`` of plant time (lockstep: now, as fast as it
        goes; free-run: waits that long on the wall clock)."""
        if self.mode == "lockstep":
            self.run_steps(int(round(seconds / self.period_s)))
            return
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            time.sleep(min(left, 0.02))
            lib.hs_session_poll(self._h)
        lib.hs_session_poll(self._h)

    def run_until(self, predicate: Callable[[State], bool], timeout_s: float, axis: int = 0) -> State:
        """Runs until ``predicate(state)`` is true for the newest step's
        state, for at most ``timeout_s`` (plant time in lockstep, wall time
        in free-run). Returns that state; raises TimeoutError with the last
        state when it never came true."""
        if self.mode == "lockstep":
            n = int(round(timeout_s / self.period_s))
            for _ in range(n):
                self.run_steps(1)
                s = self.state(axis)
                if predicate(s):
                    return s
        else:
            end = time.monotonic() + timeout_s
            while time.monotonic() < end:
                time.sleep(0.005)
                lib.hs_session_poll(self._h)
                s = self.state(axis)
                if s is not None and predicate(s):
                    return s
        raise TimeoutError(f"run_until: not true within {timeout_s} s; last state: {self.state(axis)}")

    # ---- live controls ----

    def inject(self, fault: str, name: Optional[str] = None, **params: Union[float, int, str]) -> str:
        """Switches a fault on from the next step (kinds and keys as in a
        scenario's [fault] section; at_s and duration_s are not used: it
        acts until :meth:`clear`). Returns its name (default: the kind)."""
        name = name or fault
        pairs = [f"{k}={v!r}" if isinstance(v, float) else f"{k}={v}" for k, v in params.items()]
        arr = strings(pairs)
        e = Err()
        check(lib.hs_session_inject(self._h, name.encode(), fault.encode(), arr, len(pairs), ctypes.byref(e)), e)
        return name

    def clear(self, name: str) -> None:
        """Switches a live fault off from the next step."""
        e = Err()
        check(lib.hs_session_clear(self._h, name.encode(), ctypes.byref(e)), e)

    def set_load(self, load_Nm: float, axis: int = 0) -> None:
        """The load torque at the output shaft, from the next step (recorded)."""
        e = Err()
        check(lib.hs_session_set_load(self._h, axis, float(load_Nm), ctypes.byref(e)), e)

    def set_vbat(self, vbat_V: float) -> None:
        """The supply voltage on every axis, from the next step (recorded)."""
        e = Err()
        check(lib.hs_session_set_vbat(self._h, float(vbat_V), ctypes.byref(e)), e)

    # ---- reading ----

    def _rows(self):
        n = ctypes.c_size_t()
        p = lib.hs_session_rows(self._h, ctypes.byref(n))
        return p, n.value

    def state(self, axis: int = 0) -> Optional[State]:
        """The newest step's state of one axis (None before the first step)."""
        if self.mode == "free-run":
            lib.hs_session_poll(self._h)
        p, n = self._rows()
        if n < self.axes:
            return None
        r: TraceRow = p[n - self.axes + axis]
        s = r.s
        return State(
            r.t_s, r.axis, s.duty, s.voltage_V, s.current_A, s.torque_Nm, s.omega_rad_s, s.theta_rad,
            s.count, r.cmd_seq, r.status, r.faults, lib.hs_session_setpoint(self._h),
        )  # fmt: skip

    @property
    def trace(self) -> Trace:
        """Every step so far (a copy; axis 0, ``.axis(k)`` for others)."""
        if self.mode == "free-run":
            lib.hs_session_poll(self._h)
        p, n = self._rows()
        return Trace(rows_to_array(p, n), HIL_COLUMNS)

    def faults(self) -> List[FaultWindow]:
        """Every fault slot with its window in plant time."""
        out = []
        for k in range(lib.hs_session_fault_count(self._h)):
            f = lib.hs_session_fault(self._h, k).contents
            out.append(
                FaultWindow(f.name.decode(), lib.hs_fault_kind_name(f.kind).decode(), f.axis, f.at_s, f.duration_s, k)
            )
        return out

    def counts(self) -> Dict[str, object]:
        """The session's counters (steps, timeouts, overruns, ...) and what
        the faults did."""
        c, fs = HilCounts(), FaultStats()
        lib.hs_session_counts(self._h, ctypes.byref(c))
        lib.hs_session_fault_stats(self._h, ctypes.byref(fs))
        out: Dict[str, object] = {n: getattr(c, n) for n, _ in HilCounts._fields_}
        out.update({n: getattr(fs, n) for n, _ in FaultStats._fields_ if n != "active_steps"})
        return out

    # ---- ending ----

    def stop(self) -> Dict[str, object]:
        """Stops (free-run: joins the engine) and attaches the summary:
        the counters, the plant time and the faults' windows."""
        if self._h and self.summary is None:
            if self._started:
                lib.hs_session_stop(self._h)
            self.summary = dict(self.counts(), t_s=self.t_s, faults=self.faults())
        return self.summary or {}

    def close(self) -> None:
        """Stops and frees the session (the record file is closed then)."""
        if self._h:
            self.stop()
            lib.hs_session_free(self._h)
            self._h = ctypes.c_void_p()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass

    def __enter__(self) -> "Session":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Session({self.motor.name!r}, {self.mode}, {self.period_s * 1e6:g} us, {self.axes} axes, t = {self.t_s:g} s)"


__all__ = ["Session", "State", "FaultWindow", "ReferenceEcu", "ManualEcu"]
