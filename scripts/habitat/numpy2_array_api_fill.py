"""Lets habitat-sim 0.2.2 wheels run under numpy 2 (loaded at start-up by ``coneqsa_numpy2_fill.pth``).

Those wheels carry pybind11 < 2.12, whose Eigen caster calls numpy's C-API function ``PyArray_CopyInto``
(slot 82 of the C-API table). numpy 2 removed it and leaves the slot NULL, so assigning a list to a
sensor's resolution crashes the process. We put a function with the same contract in the empty slot:
copy ``src`` into ``dst`` with unsafe casting, return 0 on success and -1 on failure.
numpy 1.x keeps the slot filled, and then nothing is changed.
"""

import ctypes

import numpy

_COPY_INTO_SLOT = 82


def _api_table():
    """numpy's C-API function table, or None on numpy 1.x (where nothing needs filling)."""
    core = getattr(numpy, "_core", None)
    if core is None:
        return None
    capsule = core._multiarray_umath._ARRAY_API
    get_pointer = ctypes.pythonapi.PyCapsule_GetPointer
    get_pointer.restype, get_pointer.argtypes = ctypes.c_void_p, [ctypes.py_object, ctypes.c_char_p]
    return (ctypes.c_void_p * (_COPY_INTO_SLOT + 1)).from_address(get_pointer(capsule, None))


@ctypes.CFUNCTYPE(ctypes.c_int, ctypes.py_object, ctypes.py_object)
def _copy_into(dst, src):
    try:
        numpy.copyto(dst, src, casting="unsafe")
    except Exception:  # a failed copy is reported to the caller by the return value
        return -1
    return 0


_table = _api_table()
if _table is not None and not _table[_COPY_INTO_SLOT]:
    _table[_COPY_INTO_SLOT] = ctypes.cast(_copy_into, ctypes.c_void_p).value
