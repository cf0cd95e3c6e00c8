cimport cython

@cython.final
cdef class Moves:
    cdef readonly int[::1] lead, then, rest_from, rest_to, rest
    cdef public Py_ssize_t size, entries
cdef bint COMPILED
