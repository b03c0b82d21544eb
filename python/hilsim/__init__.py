"""hilsim from Python: the motor plant, scenarios, campaigns,
identification, a pure-Python wire client, an in-process HIL session for
tests, and a pytest plugin (docs/python.md).

>>> import hilsim
>>> tr = hilsim.simulate("re30-48v", duty_profile=1.0, dt_s=1e-4, duration_s=0.1)
>>> tr.speed_rpm[-1]
>>> with hilsim.Session(motor="re30-48v") as hil:
...     hil.ecu.setpoint(3000)
...     hil.run(0.3)

Bindings over libhilsim with ctypes; see :mod:`hilsim._lib` for how the
library is found (beside the package, HILSIM_LIB, the install prefix, the
system).
"""

try:
    from . import campaign
    from ._lib import LIB_PATH, HilsimError
    from .ident import Estimate, Identification, identify
    from .motor import KEYS as MOTOR_KEYS
    from .motor import Motor, presets
    from .plant import SAMPLE_DTYPE, Plant, Trace, simulate
    from .scenario import AssertionResult, Result, Scenario
    from .session import FaultWindow, ManualEcu, ReferenceEcu, Session, State
    from .wire import Link, ProtocolError
except ImportError as _missing:  # no libhilsim: the pytest plugin must still load
    if "libhilsim.so not found" not in str(_missing):
        raise
    _MISSING = _missing

    def __getattr__(name: str):
        raise _MISSING


__version__ = "0.1.0"

__all__ = [
    "HilsimError",
    "LIB_PATH",
    "campaign",
    "Motor",
    "MOTOR_KEYS",
    "presets",
    "Plant",
    "Trace",
    "SAMPLE_DTYPE",
    "simulate",
    "Scenario",
    "Result",
    "AssertionResult",
    "identify",
    "Identification",
    "Estimate",
    "Session",
    "State",
    "FaultWindow",
    "ReferenceEcu",
    "ManualEcu",
    "Link",
    "ProtocolError",
]
