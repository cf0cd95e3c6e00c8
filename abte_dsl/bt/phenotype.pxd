cimport cython

cdef Py_ssize_t SLOTS, OPEN, CLOSE, LEAF
cdef bint COMPILED

cpdef Py_ssize_t slot(str text, Py_ssize_t start, Py_ssize_t end)

@cython.locals(piece=str, entry=Py_ssize_t)
cpdef Py_ssize_t entry_at(str text, Py_ssize_t start, Py_ssize_t end, list slots)

@cython.locals(slots=list, found=list, pos=Py_ssize_t, size=Py_ssize_t, end=Py_ssize_t, entry=Py_ssize_t)
cpdef list entries(str text, object tokens)

@cython.locals(found=list, least=list, most=list, codes=list, ends=list, opened=list, levels=list,
               depth=Py_ssize_t, width=Py_ssize_t, entry=Py_ssize_t, kind=Py_ssize_t, code=Py_ssize_t,
               i=Py_ssize_t, j=Py_ssize_t, n=Py_ssize_t, children=Py_ssize_t, here=Py_ssize_t,
               deepest=Py_ssize_t, opener=Py_ssize_t, low=Py_ssize_t, high=Py_ssize_t, limit=Py_ssize_t)
cpdef tuple flatten(str text, object tokens)
