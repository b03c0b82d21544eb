"""hilsim's DBC bit packing against an independent implementation,
python3-canmatrix, on hundreds of random values per frame: Intel and
Motorola, signed, odd lengths up to 64 bits, a 29-bit id, a 64-byte CAN FD
frame, the example matrix, and a matrix with the constructs production
files hold (names starting with a digit, a multi-line BU_, VAL_TABLE_,
BO_TX_BU_, VECTOR__INDEPENDENT_SIG_MSG, escaped quotes, comments on
missing frames)."""

import ctypes
import random

import pytest

from conftest import ROOT
from hilsim import _lib
from hilsim._lib import Err, lib, part

import canmatrix.formats  # noqa: E402  (python3-canmatrix, from install-deps: never skipped)

can = part("can")  # the DBC reader is the CAN part's

for name, res, args in [
    ("hs_dbc_load_file", ctypes.c_int, [ctypes.c_char_p, ctypes.c_void_p, ctypes.POINTER(Err)]),
    ("hs_dbc_free", None, [ctypes.c_void_p]),
    ("hs_dbc_message_by_name", ctypes.c_void_p, [ctypes.c_void_p, ctypes.c_char_p]),
    ("hs_dbc_signal_by_name", ctypes.c_void_p, [ctypes.c_void_p, ctypes.c_char_p]),
    ("hs_dbc_get_raw", ctypes.c_uint64, [ctypes.c_char_p, ctypes.c_void_p]),
    ("hs_dbc_set_raw", None, [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_uint64]),
    ("hs_dbc_raw_to_int", ctypes.c_int64, [ctypes.c_void_p, ctypes.c_uint64]),
]:  # fmt: skip
    getattr(can, name).restype = res
    getattr(can, name).argtypes = args

FILES = [ROOT / "tests" / "can" / n for n in ("packing.dbc", "fd.dbc", "real-world.dbc")] + [
    ROOT / "examples" / "can" / "motor.dbc"
]
# Vector's store for signals on no frame: canmatrix lists it as a frame,
# hilsim drops it (nothing sends it)
PSEUDO = "VECTOR__INDEPENDENT_SIG_MSG"


class HsDbc:
    def __init__(self, path):
        self.buf = ctypes.create_string_buffer(lib.hs_struct_size(b"hs_dbc"))
        e = Err()
        _lib.check(can.hs_dbc_load_file(str(path).encode(), self.buf, ctypes.byref(e)), e)

    def signal(self, frame, sig):
        m = can.hs_dbc_message_by_name(self.buf, frame.encode())
        assert m, frame
        s = can.hs_dbc_signal_by_name(m, sig.encode())
        assert s, sig
        return s

    def __del__(self):
        can.hs_dbc_free(self.buf)


def raw_range(sig):
    n = int(sig.size)
    return (-(1 << (n - 1)), (1 << (n - 1)) - 1) if sig.is_signed else (0, (1 << n) - 1)


@pytest.mark.parametrize("path", FILES, ids=[f.name for f in FILES])
def test_packing_matches_canmatrix(path):
    db = canmatrix.formats.loadp_flat(str(path))
    hs = HsDbc(path)
    rng = random.Random(20261213)
    checked = 0
    frames = [f for f in db.frames if f.name != PSEUDO]
    for frame in frames:
        sigs = {s.name: hs.signal(frame.name, s.name) for s in frame.signals}
        for _ in range(300):
            raws = {}
            for s in frame.signals:
                lo, hi = raw_range(s)
                # the edges as often as the middle
                raws[s.name] = rng.choice([lo, hi, 0, rng.randint(lo, hi), rng.randint(lo, hi)])
            data = bytes(frame.encode(raws))
            assert len(data) == frame.size
            # hilsim reads what canmatrix packed ...
            for s in frame.signals:
                sp, raw = sigs[s.name], can.hs_dbc_get_raw(data, sigs[s.name])
                got = can.hs_dbc_raw_to_int(sp, raw) if s.is_signed else raw
                assert got == raws[s.name], s.name
            # ... and packs the same bytes
            buf = ctypes.create_string_buffer(frame.size)
            for name, sp in sigs.items():
                can.hs_dbc_set_raw(buf, sp, raws[name] & ((1 << 64) - 1))
            assert buf.raw == data, frame.name
            checked += 1
    assert checked == 300 * len(frames)
