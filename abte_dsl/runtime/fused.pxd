cimport cython

cdef Py_ssize_t SEQUENCE, FALLBACK, INVERTER, FORCE_SUCCESS, FORCE_FAILURE, ALWAYS_SUCCESS, ALWAYS_FAILURE, RETRY
cdef Py_ssize_t MAX_ATTEMPTS, LEAF

@cython.final
cdef class Program:
    cdef public list ops, ends
    cdef public tuple leaves

    @cython.locals(op=Py_ssize_t, want=bint, j=Py_ssize_t, end=Py_ssize_t)
    cpdef bint run(self, Py_ssize_t i) except -1
