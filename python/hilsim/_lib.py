"""Loading libhilsim and the ctypes mirrors of its public structs.

ctypes (the standard library) rather than cffi: no build step and no
compiler at install time, and the structs are few and plain. Each mirror is
checked against the library's own ``hs_struct_size()`` when the library is
loaded, so a header that changed without this file fails loudly at import,
never with wrong numbers.

The library is looked for, in order:

1. beside this package (a wheel that bundles it);
2. ``HILSIM_LIB``: the file, or the folder that holds it;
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

c_double = ctypes.c_double
c_int = ctypes.c_int
c_uint = ctypes.c_uint
c_u8 = ctypes.c_uint8
c_u32 = ctypes.c_uint32
c_u64 = ctypes.c_uint64
c_i64 = ctypes.c_int64
c_size = ctypes.c_size_t
c_bool = ctypes.c_bool
c_char_p = ctypes.c_char_p
c_void_p = ctypes.c_void_p

HS_SCN_MAX = 32
HS_PROTO_MAX_AXES = 16
HS_SCN_MAX_MOTOR_SETS = 16


class HilsimError(Exception):
    """A hilsim call failed; the message is the library's (file, line, key
    and value where it has them)."""

    def __init__(self, message: str, status: int = -1):
        super().__init__(message)
        self.status = status


class Err(ctypes.Structure):
    _fields_ = [("msg", ctypes.c_char * 512)]


class MotorParams(ctypes.Structure):
    _fields_ = [
        ("R_ohm", c_double),
        ("L_H", c_double),
        ("Kt_Nm_per_A", c_double),
        ("Ke_V_s_per_rad", c_double),
        ("Vbat_V", c_double),
        ("J_kg_m2", c_double),
        ("b_Nm_s_per_rad", c_double),
        ("tau_coulomb_Nm", c_double),
        ("gear_ratio", c_double),
        ("cpr", c_u32),
        ("counter_bits", c_uint),
        ("duty_mode", c_int),
        ("tau_static_Nm", c_double),
        ("Rth_winding_housing_K_per_W", c_double),
        ("Rth_housing_ambient_K_per_W", c_double),
        ("tau_winding_s", c_double),
        ("tau_motor_s", c_double),
        ("T_ambient_C", c_double),
        ("T_ref_C", c_double),
        ("R_tempco_per_K", c_double),
        ("Kt_tempco_per_K", c_double),
        ("drive", c_int),
        ("zero_duty", c_int),
        ("resolve", c_int),
        ("pwm_hz", c_double),
        ("dead_time_s", c_double),
        ("V_diode_V", c_double),
        ("current_limit_A", c_double),
        ("sample_point", c_double),
        ("stribeck_speed_rad_s", c_double),
    ]


class AxisSample(ctypes.Structure):
    _fields_ = [
        ("duty", c_double),
        ("voltage_V", c_double),
        ("current_A", c_double),
        ("torque_Nm", c_double),
        ("omega_rad_s", c_double),
        ("theta_rad", c_double),
        ("count", c_i64),
        ("winding_C", c_double),
        ("current_sampled_A", c_double),
    ]


class AxisCounters(ctypes.Structure):
    _fields_ = [
        (n, c_u64)
        for n in ("duty_nan", "duty_clamped", "enc_saturated", "nonfinite_steps", "current_limited")
    ]


class TraceRow(ctypes.Structure):
    _fields_ = [
        ("t_s", c_double),
        ("cmd_seq", c_u32),
        ("axis", c_u8),
        ("status", c_u8),
        ("faults", c_u32),
        ("s", AxisSample),
    ]


class Fault(ctypes.Structure):
    _fields_ = [
        ("kind", c_int),
        ("name", ctypes.c_char * 48),
        ("line", c_int),
        ("axis", c_uint),
        ("at_s", c_double),
        ("duration_s", c_double),
        ("p", c_double),
        ("value", c_double),
    ]


class Profile(ctypes.Structure):
    _fields_ = [
        ("n", c_size),
        ("t_s", ctypes.POINTER(c_double)),
        ("value", ctypes.POINTER(c_double)),
        ("ramp", ctypes.POINTER(c_bool)),
        ("before", c_double),
    ]


class Event(ctypes.Structure):
    _fields_ = [
        ("kind", c_int),
        ("name", ctypes.c_char * 48),
        ("line", c_int),
        ("axis", c_uint),
        ("at_s", c_double),
        ("value", c_double),
        ("table", Profile),
    ]


class Assertion(ctypes.Structure):
    _fields_ = [
        ("kind", c_int),
        ("name", ctypes.c_char * 48),
        ("line", c_int),
        ("axis", c_uint),
    ] + [(n, c_double) for n in ("step_at_s", "band_pct", "max", "min", "from_s", "to_s", "within_ms", "threshold")] + [
        ("below", c_bool),
        ("signal", ctypes.c_char * 16),
        ("fault", c_int),
    ]


class ScenarioStruct(ctypes.Structure):
    _fields_ = [
        ("path", ctypes.c_char * 512),
        ("dir", ctypes.c_char * 512),
        ("name", ctypes.c_char * 64),
        ("motor", ctypes.c_char * 512),
        ("axes", c_uint),
        ("axis_motor", (ctypes.c_char * 256) * HS_PROTO_MAX_AXES),
        ("motor_line", c_int),
        ("link_line", c_int),
        ("axis_motor_line", c_int * HS_PROTO_MAX_AXES),
        ("period_s", c_double),
        ("duration_s", c_double),
        ("solver", c_int),
        ("realtime", c_bool),
        ("seed", c_u64),
        ("watchdog", c_u32),
        ("overrun", c_int),
        ("link", ctypes.c_char * 128),
        ("ecu", c_int),
        ("setpoint", ctypes.c_char * 512),
        ("ecu_args", ctypes.c_char * 512),
        ("ecu_command", ctypes.c_char * 1024),
        ("ecu_plugin", ctypes.c_char * 512),
        ("ecu_firmware", ctypes.c_char * 512),
        ("time_scale", c_uint),
        ("motor_set", ((ctypes.c_char * 64) * 2) * HS_SCN_MAX_MOTOR_SETS),
        ("n_motor_sets", c_int),
        ("fault", Fault * HS_SCN_MAX),
        ("n_faults", c_int),
        ("event", Event * HS_SCN_MAX),
        ("n_events", c_int),
        ("assertion", Assertion * HS_SCN_MAX),
        ("n_asserts", c_int),
        ("can_dbc", ctypes.c_char * 512),
        ("can_map", ctypes.c_char * 512),
        ("plant", ctypes.c_char * 512),
        ("plant_map", ctypes.c_char * 512),
        ("plant_line", c_int),
    ]


PROGRESS_FN = ctypes.CFUNCTYPE(None, c_void_p, c_void_p, c_double)


class ScenarioOpts(ctypes.Structure):
    _fields_ = [
        ("ecu_exe", c_char_p),
        ("firmware", c_char_p),
        ("out_dir", c_char_p),
        ("progress", PROGRESS_FN),
        ("progress_ctx", c_void_p),
        ("force_timing", c_bool),
        ("fmu_in_process", c_bool),
        ("tap_started", c_void_p),
        ("tap_row", c_void_p),
        ("tap_cycle", c_void_p),
        ("tap_stopped", c_void_p),
        ("tap_ctx", c_void_p),
    ]


class AssertResult(ctypes.Structure):
    _fields_ = [("pass_", c_bool), ("measured", c_double), ("detail", ctypes.c_char * 256)]


class RunCounts(ctypes.Structure):
    _fields_ = [("overruns", c_u64), ("missed", c_u64), ("timeouts", c_u64)]


class FaultStats(ctypes.Structure):
    _fields_ = [("active_steps", c_u64 * HS_SCN_MAX)] + [
        (n, c_u64)
        for n in (
            "encoder_dropped",
            "replies_dropped",
            "replies_corrupted",
            "replies_duplicated",
            "replies_reordered",
            "replies_delayed",
        )
    ]


class ScenarioResult(ctypes.Structure):
    _fields_ = [
        ("ran", c_bool),
        ("error", ctypes.c_char * 512),
        ("n_failed", c_int),
        ("assertion", AssertResult * HS_SCN_MAX),
        ("counts", RunCounts),
        ("faults", FaultStats),
        ("steps", c_u64),
        ("slipped_steps", c_u64),
        ("deferred", c_u64),
        ("offset_s", c_double),
        ("seconds", c_double),
        ("ecu_exit", c_int),
        ("ecu_bad_duties", c_u64),
        ("note", ctypes.c_char * 256),
        ("rows", ctypes.POINTER(TraceRow)),
        ("n_rows", c_size),
    ]


class HilCounts(ctypes.Structure):
    _fields_ = [
        ("steps", c_u64),
        ("timeouts", c_u64),
        ("timeout_active", c_bool),
        ("deferred", c_u64),
        ("slipped_steps", c_u64),
        ("overruns", c_u64),
        ("resets", c_u64),
        ("trace_dropped", c_u64),
        ("record_dropped", c_u64),
        ("safe_state", c_bool),
    ]


class SessionCfg(ctypes.Structure):
    _fields_ = [
        ("motor", MotorParams),
        ("n_axes", c_uint),
        ("period_s", c_double),
        ("solver", c_int),
        ("seed", c_u64),
        ("ecu", c_int),
        ("ecu_args", c_char_p),
        ("realtime", c_bool),
        ("priority", c_int),
        ("record", c_char_p),
    ]


class Log(ctypes.Structure):
    _fields_ = [
        ("n", c_size),
        ("t_s", ctypes.POINTER(c_double)),
        ("voltage_V", ctypes.POINTER(c_double)),
        ("theta_rad", ctypes.POINTER(c_double)),
        ("current_A", ctypes.POINTER(c_double)),
        ("dt_s", c_double),
        ("from_counts", c_bool),
    ]


class LogOpts(ctypes.Structure):
    _fields_ = [("vbat_V", c_double), ("cpr", c_uint), ("ignore_current", c_bool)]


class EstimateStruct(ctypes.Structure):
    _fields_ = [("value", c_double), ("se", c_double), ("determined", c_bool), ("how", c_char_p)]


class IdentOpts(ctypes.Structure):
    _fields_ = [
        ("fix_R_ohm", c_double),
        ("assume_b", c_double),
        ("vbat_V", c_double),
        ("cpr", c_uint),
        ("first", c_size),
        ("count", c_size),
        ("fix_L", c_bool),
        ("fix_L_H", c_double),
    ]


IDENT_NAMES = ("g", "p", "f", "R", "L", "Kt", "Ke", "J", "b", "tau_c")


class IdentResult(ctypes.Structure):
    _fields_ = [(n, EstimateStruct) for n in IDENT_NAMES] + [
        ("individual", c_bool),
        ("used_current", c_bool),
        ("notes", ctypes.c_char * 1024),
        ("fit_nrmse", c_double),
        ("rows", c_size),
    ]


# The mirrors, by the C name hs_struct_size() knows them under.
MIRRORS = {
    "hs_motor_params": MotorParams,
    "hs_axis_sample": AxisSample,
    "hs_axis_counters": AxisCounters,
    "hs_trace_row": TraceRow,
    "hs_err": Err,
    "hs_fault": Fault,
    "hs_fault_stats": FaultStats,
    "hs_hil_counts": HilCounts,
    "hs_assert_result": AssertResult,
    "hs_run_counts": RunCounts,
    "hs_scenario": ScenarioStruct,
    "hs_scenario_opts": ScenarioOpts,
    "hs_scenario_result": ScenarioResult,
    "hs_session_cfg": SessionCfg,
    "hs_log": Log,
    "hs_log_opts": LogOpts,
    "hs_estimate": EstimateStruct,
    "hs_ident_opts": IdentOpts,
    "hs_ident_result": IdentResult,
}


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
for _name, _struct in MIRRORS.items():
    _c = lib.hs_struct_size(_name.encode())
    if _c != ctypes.sizeof(_struct):
        raise ImportError(
            f"hilsim: {LIB_PATH}: struct {_name} is {_c} bytes there and "
            f"{ctypes.sizeof(_struct)} in this package: the package and the library are "
            "from different versions"
        )


def _proto(name: str, restype, *argtypes) -> None:
    f = getattr(lib, name)
    f.restype = restype
    f.argtypes = list(argtypes)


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
_proto("hs_scenario_load_set", c_int, c_char_p, P(c_char_p), c_int, P(ScenarioStruct), P(Err))
_proto("hs_scenario_free", None, P(ScenarioStruct))
_proto("hs_scenario_run", c_int, P(ScenarioStruct), P(ScenarioOpts), P(ScenarioResult), P(Err))
_proto("hs_scenario_result_free", None, P(ScenarioResult))
_proto("hs_fault_kind_name", c_char_p, c_int)
_proto("hs_identify", c_int, P(Log), P(IdentOpts), P(IdentResult), P(Err))
_proto("hs_ident_params", c_int, P(IdentResult), P(IdentOpts), P(MotorParams), P(Err))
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

