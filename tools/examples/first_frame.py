#!/usr/bin/env python3
"""first_frame.py LIBSKELBLEND.so MODEL [MAP]: the C API from Python through ctypes (no other
dependency). Blends MAP (default: the first motion for 30 frames) and prints the first frame's root
position in metres as "root x y z". Run by tests/api/test_api_install.cpp."""
import ctypes
import sys


def main():
    if len(sys.argv) not in (3, 4):
        print(__doc__.strip(), file=sys.stderr)
        return 2
    lib = ctypes.CDLL(sys.argv[1])
    lib.sb_last_error.restype = ctypes.c_char_p
    lib.sb_version.restype = ctypes.c_char_p
    lib.sb_model_open.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_void_p, ctypes.c_size_t,
                                  ctypes.POINTER(ctypes.c_void_p)]
    lib.sb_blend.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_uint64, ctypes.POINTER(ctypes.c_void_p)]
    lib.sb_result_frames.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_int)]
    lib.sb_result_root_positions.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.POINTER(ctypes.c_double),
                                             ctypes.c_size_t]
    lib.sb_result_free.argtypes = [ctypes.c_void_p]
    lib.sb_model_close.argtypes = [ctypes.c_void_p]

    def check(status):
        if status != 0:
            raise RuntimeError("skelblend error %d: %s" % (status, lib.sb_last_error().decode()))

    model = ctypes.c_void_p()
    check(lib.sb_model_open(sys.argv[2].encode(), 0, None, 0, ctypes.byref(model)))
    result = ctypes.c_void_p()
    try:
        check(lib.sb_blend(model, (sys.argv[3] if len(sys.argv) == 4 else "0:30").encode(), 0, ctypes.byref(result)))
        frames = ctypes.c_int()
        check(lib.sb_result_frames(result, ctypes.byref(frames)))
        root = (ctypes.c_double * (3 * frames.value))()
        check(lib.sb_result_root_positions(result, 0, root, len(root)))
        print("root %.6f %.6f %.6f" % (root[0], root[1], root[2]))
    finally:
        lib.sb_result_free(result)
        lib.sb_model_close(model)
    return 0


if __name__ == "__main__":
    sys.exit(main())
