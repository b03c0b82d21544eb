"""The mirrors' layout check: every field's offset and size against the
library's own table (hs_struct_field), which the C compiler laid out. The
oracle is offsetof in C; ctypes computes the mirror's layout on its own."""

import ctypes

import pytest

from hilsim import _lib
from hilsim._mirrors import MIRRORS, RunCounts, c_u64


def test_every_mirrored_field_is_where_the_library_has_it():
    n = 0
    for name, struct in MIRRORS.items():
        for field, _ in struct._fields_:
            c_name = field[:-1] if field.endswith("_") else field
            size = ctypes.c_size_t(0)
            off = _lib.lib.hs_struct_field(name.encode(), c_name.encode(), ctypes.byref(size))
            assert (off, size.value) == (getattr(struct, field).offset, getattr(struct, field).size), (
                name,
                field,
            )
            n += 1
    assert n > 150  # every mirror, not a few


def test_two_fields_of_one_size_swapped_fail_the_check():
    class Swapped(ctypes.Structure):  # hs_run_counts with overruns and missed swapped
        _fields_ = [("missed", c_u64), ("overruns", c_u64), ("timeouts", c_u64)]

    assert ctypes.sizeof(Swapped) == ctypes.sizeof(RunCounts)
    with pytest.raises(ImportError, match=r"hs_run_counts\.missed is at 8, 8 bytes in the library and at 0"):
        _lib._check_layout("hs_run_counts", Swapped)


def test_a_field_the_header_lacks_fails_the_check():
    class Extra(ctypes.Structure):
        _fields_ = [("overruns", c_u64), ("missed", c_u64), ("no_such_count", c_u64)]

    with pytest.raises(ImportError, match="no_such_count is not there in the library"):
        _lib._check_layout("hs_run_counts", Extra)


def test_unknown_names_are_refused_by_the_library():
    size = ctypes.c_size_t(7)
    off = _lib.lib.hs_struct_field(b"hs_no_such_struct", b"x", ctypes.byref(size))
    assert off == ctypes.c_size_t(-1).value and size.value == 0
