cimport cython

cdef Py_ssize_t N, M
cdef unsigned int MATRIX_A, UPPER, LOWER, TEMPER_B, TEMPER_C

@cython.final
cdef class Draws:
    cdef public object rng, getrandbits
    cdef public bint exact, held
    cdef unsigned int mt[624]
    cdef Py_ssize_t index, depth
    cdef tuple state

    @cython.locals(y=cython.uint)
    cdef unsigned int word(self) noexcept
    @cython.locals(y=cython.uint, k=Py_ssize_t, after=Py_ssize_t, ahead=Py_ssize_t)
    cdef void _twist(self) noexcept
    @cython.locals(low=cython.ulonglong, high=cython.ulonglong)
    cdef unsigned long long bits(self, Py_ssize_t k) noexcept
    @cython.locals(k=Py_ssize_t, m=Py_ssize_t, r=cython.ulonglong)
    cpdef Py_ssize_t below(self, Py_ssize_t n) except? -1
    @cython.locals(a=cython.uint, b=cython.uint)
    cpdef double random(self) except? -1.0
    cpdef Py_ssize_t between(self, Py_ssize_t a, Py_ssize_t b) except? -1
    cpdef object choice(self, object seq)
    cpdef object pick(self, object seq)
