"""Loading libhilsim and the ctypes mirrors of its public structs.

ctypes (the standard library) rather than cffi: no build step and no
compiler at install time, and the structs are few and plain. The mirrors
live in _mirrors.py; each one, field by field (offset and size), is
checked against the library's own table (``hs_struct_field()``, generated
from those mirrors' field names and laid out by the C compiler) and its
size against ``hs_struct_size()`` when the library is loaded, so a header
that changed without the mirrors fails loudly at import, never with wrong
numbers.

The library is looked for, in order:

1. beside this package (a wheel that bundles it);
2. ``HILSIM_LIB``: the file, or the folder that holds it;
   then, imported from the source tree (``python/hilsim``), that tree's
   ``build/`` (what ``make build`` made);
3. the installation prefix this package was installed into
   (``PREFIX/lib``, ``PREFIX/lib/<multiarch>``);
4. the system's search path (``ctypes.util.find_library``).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys
from pathlib import Path
from typing import Optional

import numpy as np

from ._mirrors import *  # noqa: F401,F403 (the mirrors and their constants)
from ._mirrors import MIRRORS, AxisSample, TraceRow, c_char_p, c_size

class HilsimError(Exception):
    """A hilsim call failed; the message is the library's (file, line, key
    and value where it has them)."""

    def __init__(self, message: str, status: int = -1):
        super().__init__(message)
        self.status = status


def _dtype(struct: type) -> np.dtype:
    """The NumPy dtype with the C layout of a flat struct of numbers."""
    names, formats, offsets = [], [], []
    for name, ctype in struct._fields_:
        off = getattr(struct, name).offset
        if isinstance(ctype, type) and issubclass(ctype, ctypes.Structure):
            sub = _dtype(ctype)
            for n in sub.names:
                names.append(n)
                formats.append(sub.fields[n][0])
                offsets.append(off + sub.fields[n][1])
        else:
            names.append(name)
            formats.append(np.dtype(ctype))
            offsets.append(off)
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": ctypes.sizeof(struct)})


SAMPLE_DTYPE = _dtype(AxisSample)
ROW_DTYPE = _dtype(TraceRow)


def _candidates() -> list:
    here = Path(__file__).resolve().parent
    out = [here / "libhilsim.so.0", here / "libhilsim.so"]
    env = os.environ.get("HILSIM_LIB")
    if env:
        p = Path(env)
        out += [p / "libhilsim.so.0", p / "libhilsim.so"] if p.is_dir() else [p]
    if (here.parent / "pyproject.toml").exists():  # python/hilsim in the source tree
        out.append(here.parent.parent / "build" / "libhilsim.so.0")
    # installed: PREFIX/lib/python3/dist-packages/hilsim -> PREFIX/lib[/<multiarch>]
    for up in here.parents:
        if up.name == "lib":
            out += [d / "libhilsim.so.0" for d in [up] + sorted(up.glob("*-linux-gnu"))]
            break
    found = ctypes.util.find_library("hilsim")
    if found:
        out.append(Path(found))
    return out


def _load() -> ctypes.CDLL:
    tried = []
    for c in _candidates():
        if c.name and c.exists():
            return ctypes.CDLL(str(c))
        tried.append(str(c))
    raise ImportError(
        "hilsim: libhilsim.so not found; build it (make build) and set "
        "HILSIM_LIB=path/to/build, or make install. Looked in: " + ", ".join(tried)
    )


lib = _load()
LIB_PATH = Path(lib._name).resolve()

lib.hs_struct_size.restype = c_size
lib.hs_struct_size.argtypes = [c_char_p]
lib.hs_struct_field.restype = c_size
lib.hs_struct_field.argtypes = [c_char_p, c_char_p, ctypes.POINTER(c_size)]


def _check_layout(name: str, struct: type) -> None:
    """Every field of the mirror where the library has it, and its size."""
    c = lib.hs_struct_size(name.encode())
    if c != ctypes.sizeof(struct):
        raise ImportError(
            f"hilsim: {LIB_PATH}: struct {name} is {c} bytes there and "
            f"{ctypes.sizeof(struct)} in this package: the package and the library are "
            "from different versions"
        )
    for field, ctype in struct._fields_:
        c_name = field[:-1] if field.endswith("_") else field
        size = c_size(0)
        off = lib.hs_struct_field(name.encode(), c_name.encode(), ctypes.byref(size))
        mine = getattr(struct, field)
        if off != mine.offset or size.value != mine.size:
            where = "not there" if off == ctypes.c_size_t(-1).value else f"at {off}, {size.value} bytes"
            raise ImportError(
                f"hilsim: {LIB_PATH}: {name}.{c_name} is {where} in the library and at "
                f"{mine.offset}, {mine.size} bytes in this package: the package and the "
                "library are from different versions"
            )


for _name, _struct in MIRRORS.items():
    _check_layout(_name, _struct)


def _proto(name: str, restype, *argtypes, on: Optional[ctypes.CDLL] = None) -> None:
    f = getattr(on or lib, name)
    f.restype = restype
    f.argtypes = list(argtypes)


_parts: dict = {}


def part(name: str) -> ctypes.CDLL:
    """An optional part's library, libhilsim-NAME, loaded from beside the
    core the first time it is asked for (so a core-only installation
    imports; only the calls into a missing part fail, naming the file)."""
    if name not in _parts:
        tried = [LIB_PATH.parent / f"libhilsim-{name}.so.0", LIB_PATH.parent / f"libhilsim-{name}.so"]
        found = [p for p in tried if p.exists()]
        if not found:
            raise ImportError(
                f"hilsim: the {name} part is not installed beside {LIB_PATH} (looked for "
                + ", ".join(str(p) for p in tried) + ")"
            )
        _parts[name] = ctypes.CDLL(str(found[0]))
        for args in _PART_PROTOS.get(name, []):
            _proto(*args, on=_parts[name])
    return _parts[name]


P = ctypes.POINTER
_proto("hs_motor_load", c_int, c_char_p, P(MotorParams), P(Err))
_proto("hs_motor_load_string", c_int, c_char_p, c_char_p, P(MotorParams), P(Err))
_proto("hs_motor_set_key", c_int, P(MotorParams), c_char_p, c_char_p, P(Err))
_proto("hs_motor_params_check_ranges", c_int, P(MotorParams), P(Err))
_proto("hs_motor_stall_current_A", c_double, P(MotorParams))
_proto("hs_motor_mech_time_constant_s", c_double, P(MotorParams))
_proto("hs_preset_count", c_size)
_proto("hs_preset_name", c_char_p, c_size)
_proto("hs_duty_mode_name", c_char_p, c_int)
_proto("hs_drive_mode_name", c_char_p, c_int)
_proto("hs_zero_duty_name", c_char_p, c_int)
_proto("hs_pwm_resolve_name", c_char_p, c_int)
_proto("hs_solver_from_name", c_int, c_char_p, P(c_int))
_proto("hs_solver_name", c_char_p, c_int)
_proto("hs_plant_new", c_int, c_size, P(c_void_p), P(Err))
_proto("hs_plant_free", None, c_void_p)
_proto("hs_plant_configure", c_int, c_void_p, c_size, P(MotorParams), c_int, c_double, c_bool, P(Err))
_proto("hs_plant_step", None, c_void_p, c_void_p, c_void_p, c_void_p)
_proto("hs_plant_steps", c_u64, c_void_p)
_proto("hs_plant_reset", None, c_void_p)
_proto("hs_plant_counters", None, c_void_p, c_size, P(AxisCounters))
_proto("hs_profile_parse", c_int, c_char_p, P(Profile), P(Err))
_proto("hs_profile_at", c_double, P(Profile), P(c_size), c_double)
_proto("hs_profile_free", None, P(Profile))
_proto("hs_verdict_name", c_char_p, c_int)
_proto("hs_scenario_load_set", c_int, c_char_p, P(c_char_p), c_int, P(ScenarioStruct), P(Err))
_proto("hs_scenario_free", None, P(ScenarioStruct))
_proto("hs_scenario_run", c_int, P(ScenarioStruct), P(ScenarioOpts), P(ScenarioResult), P(Err))
_proto("hs_scenario_result_free", None, P(ScenarioResult))
_proto("hs_fault_kind_name", c_char_p, c_int)
_PART_PROTOS = {
    "fmi": [("hs_fmi_register", c_int)],
    "can": [("hs_can_register", c_int)],
    "pil": [("hs_pil_register", c_int)],
    "campaign": [
        ("hs_manifest_load", c_int, c_char_p, P(Manifest), P(Err)),
        ("hs_manifest_free", None, P(Manifest)),
        ("hs_campaign_opts_defaults", None, P(CampaignOpts)),
        ("hs_campaign_engine_from_name", c_int, c_char_p, P(c_int)),
        ("hs_campaign_run", c_int, P(Manifest), P(CampaignOpts), P(CampaignOutcome), P(Err)),
        ("hs_campaign_stop", None),
    ],
    "ident": [
        ("hs_identify", c_int, P(Log), P(IdentOpts), P(IdentResult), P(Err)),
        ("hs_ident_params", c_int, P(IdentResult), P(IdentOpts), P(MotorParams), P(Err)),
    ],
}
# A part that adds kinds to the core's tables (FMUs as plant files, can:
# links, the emulated target pil) is registered at import when it is
# installed beside the core.
if (LIB_PATH.parent / "libhilsim-fmi.so.0").exists():
    part("fmi").hs_fmi_register()
if (LIB_PATH.parent / "libhilsim-can.so.0").exists():
    part("can").hs_can_register()
if (LIB_PATH.parent / "libhilsim-pil.so.0").exists():
    part("pil").hs_pil_register()
_proto("hs_session_cfg_defaults", None, P(SessionCfg))
_proto("hs_session_new", c_int, P(SessionCfg), P(c_void_p), P(Err))
_proto("hs_session_free", None, c_void_p)
_proto("hs_session_run", c_int, c_void_p, c_u64, P(Err))
_proto("hs_session_start", c_int, c_void_p, P(Err))
_proto("hs_session_stop", None, c_void_p)
_proto("hs_session_poll", c_size, c_void_p)
_proto("hs_session_set_setpoint", None, c_void_p, c_double)
_proto("hs_session_set_duty", None, c_void_p, c_uint, c_double)
_proto("hs_session_set_load", c_int, c_void_p, c_uint, c_double, P(Err))
_proto("hs_session_set_vbat", c_int, c_void_p, c_double, P(Err))
_proto("hs_session_inject", c_int, c_void_p, c_char_p, c_char_p, P(c_char_p), c_int, P(Err))
_proto("hs_session_clear", c_int, c_void_p, c_char_p, P(Err))
_proto("hs_session_rows", P(TraceRow), c_void_p, P(c_size))
_proto("hs_session_time_s", c_double, c_void_p)
_proto("hs_session_setpoint", c_double, c_void_p)
_proto("hs_session_counts", None, c_void_p, P(HilCounts))
_proto("hs_session_fault_stats", None, c_void_p, P(FaultStats))
_proto("hs_session_fault_count", c_int, c_void_p)
_proto("hs_session_fault", P(Fault), c_void_p, c_int)


def check(status: int, err: Err) -> None:
    """Raises HilsimError with the library's message for a failed status."""
    if status != 0:
        raise HilsimError(err.msg.decode(errors="replace"), status)


def strings(values) -> "ctypes.Array":
    """A C array of char* from Python strings (kept alive by the caller)."""
    arr = (c_char_p * max(1, len(values)))()
    for i, v in enumerate(values):
        arr[i] = v.encode()
    return arr


def exe(name: str) -> Optional[str]:
    """A hilsim program: HILSIM_BIN, beside the library (a build tree), the
    installation's bin folder, then PATH."""
    import shutil

    dirs = []
    if os.environ.get("HILSIM_BIN"):
        dirs.append(Path(os.environ["HILSIM_BIN"]))
    dirs += [LIB_PATH.parent, LIB_PATH.parent.parent / "bin", LIB_PATH.parent.parent.parent / "bin"]
    for d in dirs:
        c = d / name
        if c.is_file() and os.access(c, os.X_OK):
            return str(c)
    return shutil.which(name)


def firmware() -> Optional[str]:
    """The PIL firmware the build made, or the installed one."""
    for c in (
        LIB_PATH.parent / "firmware" / "hilsim-fw.elf",
        LIB_PATH.parent.parent / "share" / "hilsim" / "hilsim-fw.elf",
        LIB_PATH.parent.parent.parent / "share" / "hilsim" / "hilsim-fw.elf",
    ):
        if c.is_file():
            return str(c)
    return None

