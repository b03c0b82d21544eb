"""INI scenarios from Python: load one, run it through the library's
``hs_scenario_run`` (the same code as ``hilsim test``), read its verdicts."""

from __future__ import annotations

import ctypes
import os
from dataclasses import dataclass, field
from typing import Callable, List, Optional, Sequence, Union

from . import _lib
from ._lib import Err, ScenarioOpts, ScenarioResult, ScenarioStruct, check, lib, strings
from .plant import HIL_COLUMNS, Trace, rows_to_array


@dataclass
class AssertionResult:
    """One assertion's verdict with the figure it judged."""

    name: str
    passed: bool
    measured: float
    detail: str
    line: int

    def __str__(self) -> str:
        return f"[assert {self.name}] {'pass' if self.passed else 'FAIL'}: {self.detail}"


@dataclass
class Result:
    """What a scenario run gave. ``passed`` is True when it ran and every
    assertion passed; ``failures()`` lists the failing ones with figures.
    ``verdict`` says whose fault a failure is: "pass", "fail", "error", or
    "inconclusive" when assertions failed in a real-time run whose host did
    not keep time (``host`` has the counters that decided it; see
    ``hilsim test --help``)."""

    scenario: str
    path: str
    ran: bool
    error: str
    assertions: List[AssertionResult]
    steps: int
    counts: dict
    faults: dict
    seconds: float
    note: str
    trace: Trace = field(repr=False)
    verdict: str = "pass"
    host: dict = field(default_factory=dict)
    host_degraded: bool = False

    @property
    def inconclusive(self) -> bool:
        return self.verdict == "inconclusive"

    @property
    def passed(self) -> bool:
        return self.ran and all(a.passed for a in self.assertions)

    def failures(self) -> List[AssertionResult]:
        return [a for a in self.assertions if not a.passed]

    def summary(self) -> str:
        """One line per assertion, as ``hilsim test`` reports them."""
        if not self.ran:
            return f"{self.scenario}: did not run: {self.error}"
        word = "INCONCLUSIVE (host)" if self.inconclusive else "PASS" if self.passed else "FAIL"
        head = f"{self.scenario}: {word} ({self.steps} steps, {self.seconds:.2f} s)"
        lines = [head] + [f"  {a}" for a in self.assertions]
        if self.inconclusive or self.host_degraded:
            lines.append(f"  host timing not kept: {self.host.get('why', '')}")
        if self.note:
            lines.append(f"  note: {self.note}")
        return "\n".join(lines)


class Scenario:
    """A scenario file, parsed and validated as ``hilsim test`` does.

    >>> s = Scenario.load("examples/scenarios/step-response.ini")
    >>> r = s.run()                     # the file's ECU
    >>> r = s.run(ecu="builtin")        # the reference law in process
    >>> assert r.passed, r.summary()

    ``sets`` are ``hilsim test --set`` overrides ("motor.R_ohm=3",
    "fault.f1.at_s=0.4"). Errors raise :class:`hilsim.HilsimError` naming
    the file, line, key and value.
    """

    def __init__(self, path: str, sets: Sequence[str] = ()):
        self.path = str(path)
        self.sets = list(sets)
        self._s = ScenarioStruct()
        e = Err()
        arr = strings(self.sets)
        check(lib.hs_scenario_load_set(self.path.encode(), arr, len(self.sets), ctypes.byref(self._s), ctypes.byref(e)), e)

    @classmethod
    def load(cls, path: Union[str, os.PathLike], sets: Sequence[str] = ()) -> "Scenario":
        return cls(str(path), sets)

    @property
    def name(self) -> str:
        return self._s.name.decode()

    @property
    def duration_s(self) -> float:
        return self._s.duration_s

    @property
    def assertion_names(self) -> List[str]:
        return [self._s.assertion[k].name.decode() for k in range(self._s.n_asserts)]

    @property
    def fault_names(self) -> List[str]:
        return [self._s.fault[k].name.decode() for k in range(self._s.n_faults)]

    def run(
        self,
        ecu: Optional[str] = None,
        out_dir: Union[str, os.PathLike, None] = None,
        progress: Optional[Callable[[float], None]] = None,
    ) -> Result:
        """Runs it and judges it. ``ecu`` replaces the file's ``[ecu] kind``
        (reference, builtin, plugin, pil, ...); ``out_dir`` keeps trace.csv
        and the ECU's log there; ``progress`` gets the fraction done."""
        scn = self
        if ecu is not None:
            scn = Scenario(self.path, self.sets + [f"ecu.kind={ecu}"])
        opts = ScenarioOpts()
        ecu_exe = _lib.exe("hilsim-ecu")
        fw = _lib.firmware()
        opts.ecu_exe = ecu_exe.encode() if ecu_exe else None
        opts.firmware = fw.encode() if fw else None
        if out_dir is not None:
            os.makedirs(out_dir, exist_ok=True)
            opts.out_dir = str(out_dir).encode()
        if progress is not None:
            opts.progress = _lib.PROGRESS_FN(lambda ctx, s, f: progress(f))
        if os.geteuid() == 0:  # as hilsim test: SCHED_FIFO and locked memory when it can
            opts.rt_priority, opts.lock_memory = 80, True
        r, e = ScenarioResult(), Err()
        check(lib.hs_scenario_run(ctypes.byref(scn._s), ctypes.byref(opts), ctypes.byref(r), ctypes.byref(e)), e)
        try:
            rows = rows_to_array(r.rows, r.n_rows) if r.n_rows else rows_to_array(None, 0)
            s = scn._s
            asserts = [
                AssertionResult(
                    s.assertion[k].name.decode(),
                    bool(r.assertion[k].pass_),
                    r.assertion[k].measured,
                    r.assertion[k].detail.decode(errors="replace"),
                    s.assertion[k].line,
                )
                for k in range(s.n_asserts)
            ] if r.ran else []
            fs = r.faults
            return Result(
                scenario=s.name.decode(),
                path=self.path,
                ran=bool(r.ran),
                error=r.error.decode(errors="replace"),
                assertions=asserts,
                steps=r.steps,
                counts={"overruns": r.counts.overruns, "missed": r.counts.missed, "timeouts": r.counts.timeouts},
                faults={
                    n: getattr(fs, n)
                    for n, _ in fs._fields_
                    if n != "active_steps"
                },
                seconds=r.seconds,
                note=r.note.decode(errors="replace"),
                trace=Trace(rows, HIL_COLUMNS),
                verdict=lib.hs_verdict_name(r.verdict).decode(),
                host={
                    "virtual_time": bool(r.host.virtual_time),
                    "kept": bool(r.host.kept),
                    "cycles": r.host.cycles,
                    "overruns": r.host.overruns,
                    "missed": r.host.missed,
                    "slipped_steps": r.host.slipped_steps,
                    "wake_max_us": r.host.wake_max_us,
                    "peer_gap_max_ms": r.host.peer_gap_max_ms,
                    "why": r.host.why.decode(errors="replace"),
                    "peer": r.host.peer.decode(errors="replace"),
                },
                host_degraded=bool(r.host_degraded),
            )
        finally:
            lib.hs_scenario_result_free(ctypes.byref(r))

    def __del__(self):
        s = getattr(self, "_s", None)
        if s is not None:
            lib.hs_scenario_free(ctypes.byref(s))

    def __repr__(self) -> str:
        return f"Scenario({self.name!r}, {self.path!r})"


__all__ = ["Scenario", "Result", "AssertionResult"]
