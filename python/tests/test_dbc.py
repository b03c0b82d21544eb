"""hilsim's DBC bit packing against an independent implementation,
python3-canmatrix, on hundreds of random values per frame: Intel and
Motorola, signed, odd lengths up to 64 bits, a 29-bit id, a 64-byte CAN FD
frame, the example matrix, and a matrix with the constructs production
files hold (names starting with a digit, a multi-line BU_, VAL_TABLE_,
BO_TX_BU_, VECTOR__INDEPENDENT_SIG_MSG, escaped quotes, comments on
missing frames)."""

import ctypes
import random
import struct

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
    ("hs_dbc_first_overlap", ctypes.c_bool, [ctypes.c_void_p, ctypes.POINTER(ctypes.c_void_p),
                                              ctypes.POINTER(ctypes.c_void_p), ctypes.POINTER(ctypes.c_uint)]),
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

    def overlaps(self, frame):
        m = can.hs_dbc_message_by_name(self.buf, frame.encode())
        assert m, frame
        a, b, bit = ctypes.c_void_p(), ctypes.c_void_p(), ctypes.c_uint()
        return can.hs_dbc_first_overlap(m, ctypes.byref(a), ctypes.byref(b), ctypes.byref(bit))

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


def check_packing(frame, hs, rng, times, mux=None):
    """canmatrix packs random raw values (edges as often as the middle),
    hilsim reads each back and packs the same bytes. mux: a multiplexed
    frame's multiplexor value; its signals are then the multiplexor, the
    signals of that value and those not multiplexed."""
    present = [
        s
        for s in frame.signals
        if mux is None or s.is_multiplexer or s.mux_val is None or s.mux_val == mux
    ]
    sigs = {s.name: hs.signal(frame.name, s.name) for s in present}
    for _ in range(times):
        raws, bits = {}, {}  # bits: a float signal's IEEE 754 raw, by struct
        for s in present:
            if mux is not None and s.is_multiplexer:
                raws[s.name] = mux
                continue
            if s.is_float:  # canmatrix takes the value; struct gives its bits
                code = "<f" if int(s.size) == 32 else "<d"
                v = struct.unpack(code, struct.pack(code, rng.uniform(-1e6, 1e6)))[0]
                raws[s.name] = v
                bits[s.name] = int.from_bytes(struct.pack(code, v), "little")
                continue
            lo, hi = raw_range(s)
            raws[s.name] = rng.choice([lo, hi, 0, rng.randint(lo, hi), rng.randint(lo, hi)])
        data = bytes(frame.encode(raws))
        assert len(data) == frame.size
        # hilsim reads what canmatrix packed ...
        for s in present:
            sp, raw = sigs[s.name], can.hs_dbc_get_raw(data, sigs[s.name])
            if s.name in bits:
                assert raw == bits[s.name], (frame.name, s.name)
                continue
            got = can.hs_dbc_raw_to_int(sp, raw) if s.is_signed else raw
            assert got == raws[s.name], (frame.name, s.name)
        # ... and packs the same bytes
        buf = ctypes.create_string_buffer(frame.size)
        for name, sp in sigs.items():
            can.hs_dbc_set_raw(buf, sp, bits[name] if name in bits else raws[name] & ((1 << 64) - 1))
        assert buf.raw == data, frame.name


def check_frame(frame, hs, rng, times):
    """check_packing, a multiplexed frame for each multiplexor value."""
    if not frame.is_multiplexed:
        check_packing(frame, hs, rng, times)
        return
    for v in sorted({s.mux_val for s in frame.signals if s.mux_val is not None}):
        check_packing(frame, hs, rng, max(1, times // 4), mux=v)


@pytest.mark.parametrize("path", FILES, ids=[f.name for f in FILES])
def test_packing_matches_canmatrix(path):
    db = canmatrix.formats.loadp_flat(str(path))
    hs = HsDbc(path)
    rng = random.Random(20261213)
    frames = [f for f in db.frames if f.name != PSEUDO]
    for frame in frames:
        check_frame(frame, hs, rng, 300)
    assert frames


def fits(frame):
    """Every signal within the frame's bytes, by the DBC's bit walk (a
    Motorola signal runs down from its MSB, byte by byte); a file may hold
    one that does not (hilsim reads it with a warning, no map may use it)."""
    for s in frame.signals:
        p = s.start_bit if s.is_little_endian else s.get_startbit(bit_numbering=1)
        if s.is_little_endian:
            last = p + int(s.size) - 1
        else:
            for _ in range(int(s.size) - 1):
                p = p + 15 if p % 8 == 0 else p - 1
            last = p
        if last >= 8 * frame.size:
            return False
    return True


OPENDBC = sorted((ROOT / "tests" / "can" / "opendbc").glob("*.dbc"))
REFUSED = {}  # name: the refusal's text, for a file hilsim must refuse


@pytest.mark.parametrize("path", OPENDBC, ids=[f.name for f in OPENDBC])
def test_production_files_against_canmatrix(path):
    # tests/can/opendbc: eight files of commaai/opendbc, each read by both;
    # the frames hilsim keeps are canmatrix's, packed alike (multiplexed
    # ones per multiplexor value; frames with overlapping signals or a
    # signal that does not fit, which hilsim reads but would not send, by
    # name only)
    if path.name in REFUSED:
        with pytest.raises(_lib.HilsimError, match=REFUSED[path.name]):
            HsDbc(path)
        return
    db = canmatrix.formats.loadp_flat(str(path))
    hs = HsDbc(path)
    rng = random.Random(20261225)
    frames = [f for f in db.frames if f.name != PSEUDO]
    packed = 0
    for frame in frames:
        for sig in frame.signals:
            hs.signal(frame.name, sig.name)  # every frame and signal canmatrix has
        if hs.overlaps(frame.name) or not fits(frame):
            continue
        check_frame(frame, hs, rng, 20)
        packed += 1
    assert frames and packed
