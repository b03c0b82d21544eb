"""Motor parameters: a config file or a built-in preset, read and set by the
config keys' names (units in the names, as in C)."""

from __future__ import annotations

import ctypes
import os
from typing import List, Union


from ._lib import Err, MotorParams, check, lib

#: The config keys, in the order of ``hs_motor_params``.
KEYS = (
    "R_ohm",
    "L_H",
    "Kt_Nm_per_A",
    "Ke_V_s_per_rad",
    "Vbat_V",
    "J_kg_m2",
    "b_Nm_s_per_rad",
    "tau_coulomb_Nm",
    "gear_ratio",
    "cpr",
    "counter_bits",
    "duty_mode",
    "tau_static_Nm",
    "Rth_winding_housing_K_per_W",
    "Rth_housing_ambient_K_per_W",
    "tau_winding_s",
    "tau_motor_s",
    "T_ambient_C",
    "T_ref_C",
    "R_tempco_per_K",
    "Kt_tempco_per_K",
    "drive",
    "zero_duty",
    "resolve",
    "pwm_hz",
    "dead_time_s",
    "V_diode_V",
    "current_limit_A",
    "sample_point",
    "stribeck_speed_rad_s",
)

# the keys whose values are names, and the library's name for each number
_NAMES = {
    "duty_mode": lambda v: lib.hs_duty_mode_name(v),
    "drive": lambda v: lib.hs_drive_mode_name(v),
    "zero_duty": lambda v: lib.hs_zero_duty_name(v),
    "resolve": lambda v: lib.hs_pwm_resolve_name(v),
}


class Motor:
    """A DC motor's parameters, validated as the INI loader validates them.

    >>> m = Motor.load("re30-48v")        # a preset, or a config file's path
    >>> m.R_ohm                           # ohm
    >>> m.R_ohm = 3.0                     # checked against the key's range
    >>> m.set(J_kg_m2=4e-6, cpr=1024)     # several at once

    Setting a key goes through the library's ``hs_motor_set_key``: the same
    ranges and messages as a config file or a scenario's ``motor.KEY``.
    """

    __slots__ = ("_p", "name")

    def __init__(self, params: MotorParams, name: str = "motor"):
        if not isinstance(params, MotorParams):
            hint = (
                f"; for a preset or a config file, Motor.load({params!r})"
                if isinstance(params, (str, os.PathLike))
                else ""
            )
            raise TypeError(
                f"Motor() takes the library's MotorParams, not {type(params).__name__}{hint}"
            )
        object.__setattr__(self, "_p", params)
        object.__setattr__(self, "name", name)

    @classmethod
    def load(cls, file_or_preset: Union[str, "os.PathLike[str]"]) -> "Motor":
        """A preset's name (see :func:`presets`) or a motor config file.
        Raises :class:`hilsim.HilsimError` naming the file, line, key and value."""
        p, e = MotorParams(), Err()
        check(lib.hs_motor_load(str(file_or_preset).encode(), ctypes.byref(p), ctypes.byref(e)), e)
        return cls(p, str(file_or_preset))

    @classmethod
    def from_string(cls, text: str, name: str = "<string>") -> "Motor":
        """A motor config given as INI text; ``name`` is used in messages."""
        p, e = MotorParams(), Err()
        check(lib.hs_motor_load_string(text.encode(), name.encode(), ctypes.byref(p), ctypes.byref(e)), e)
        return cls(p, name)

    def set(self, **keys: Union[float, int, str]) -> "Motor":
        """Sets config keys by name (``R_ohm=3.0``); returns self."""
        for k, v in keys.items():
            setattr(self, k, v)
        return self

    def copy(self) -> "Motor":
        p = MotorParams()
        ctypes.memmove(ctypes.byref(p), ctypes.byref(self._p), ctypes.sizeof(p))
        return Motor(p, self.name)

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in KEYS}

    @property
    def stall_current_A(self) -> float:
        """Vbat / R: the current at duty 1 with the rotor held."""
        return lib.hs_motor_stall_current_A(ctypes.byref(self._p))

    @property
    def mech_time_constant_s(self) -> float:
        """The mechanical time constant J R / (Kt Ke + R b), seconds."""
        return lib.hs_motor_mech_time_constant_s(ctypes.byref(self._p))

    def __getattr__(self, key: str):
        if key not in KEYS:
            raise AttributeError(f"Motor has no key {key!r} (keys: {', '.join(KEYS)})")
        v = getattr(self._p, key)
        if key in _NAMES:
            return _NAMES[key](v).decode()
        return v

    def __setattr__(self, key: str, value) -> None:
        if key not in KEYS:
            raise AttributeError(f"Motor has no key {key!r} (keys: {', '.join(KEYS)})")
        text = repr(float(value)) if isinstance(value, float) else str(value)
        e = Err()
        check(lib.hs_motor_set_key(ctypes.byref(self._p), key.encode(), text.encode(), ctypes.byref(e)), e)

    def __repr__(self) -> str:
        inner = ", ".join(f"{k}={getattr(self, k)!r}" for k in KEYS)
        return f"Motor({self.name!r}: {inner})"


def presets() -> List[str]:
    """The built-in presets' names."""
    return [lib.hs_preset_name(i).decode() for i in range(lib.hs_preset_count())]


def as_motor(m: Union["Motor", str]) -> "Motor":
    """A Motor, or a preset name / config path loaded as one."""
    return m if isinstance(m, Motor) else Motor.load(m)


__all__ = ["Motor", "presets", "KEYS", "as_motor"]

