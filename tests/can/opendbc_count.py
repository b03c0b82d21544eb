"""How many DBC files of a folder hilsim's reader accepts, and the first
error of each it refuses (the count in tests/can/opendbc/README.md).
usage: build/pyenv/bin/python tests/can/opendbc_count.py DIR"""

import ctypes
import pathlib
import sys

from hilsim._lib import Err, lib, part

can = part("can")
can.hs_dbc_load_file.argtypes = [ctypes.c_char_p, ctypes.c_void_p, ctypes.POINTER(Err)]
can.hs_dbc_free.argtypes = [ctypes.c_void_p]
files = sorted(pathlib.Path(sys.argv[1]).rglob("*.dbc"))
ok = 0
for f in files:
    buf = ctypes.create_string_buffer(lib.hs_struct_size(b"hs_dbc"))
    e = Err()
    if can.hs_dbc_load_file(str(f).encode(), buf, ctypes.byref(e)) == 0:
        ok += 1
        can.hs_dbc_free(buf)
    else:
        print("refused:", e.msg.decode())
print(f"accepted {ok} of {len(files)}")
