cimport cython

cdef Py_ssize_t OPEN, CLOSE, LEAF, ASCII
cdef bint COMPILED

cdef class Tokens:
    cdef public dict pieces
    cdef public list tags, least, most, family
    cdef readonly int[::1] step, accept

@cython.locals(step="int[::1]", accept="int[::1]", found=list, node=Py_ssize_t, entry=Py_ssize_t, data=bytes,
               c=cython.uchar)
cpdef list entries(str text, Tokens tokens)

@cython.locals(found=list, least=list, most=list, family=list, codes=list, ends=list, opened="Py_ssize_t[201]",
               levels="Py_ssize_t[201]", depth=Py_ssize_t, width=Py_ssize_t, reached=Py_ssize_t, n=Py_ssize_t,
               entry=Py_ssize_t, kind=Py_ssize_t, code=Py_ssize_t, i=Py_ssize_t, j=Py_ssize_t,
               children=Py_ssize_t, deepest=Py_ssize_t, low=Py_ssize_t, high=Py_ssize_t, limit=Py_ssize_t)
cpdef tuple flatten(str text, Tokens tokens)
