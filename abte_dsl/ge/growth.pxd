cimport cython

@cython.locals(texts=list, steps=list, exact=bint, stack=list, choices=list, out=list, expanded=Py_ssize_t,
               s=Py_ssize_t, n=Py_ssize_t, width=Py_ssize_t, j=Py_ssize_t, moves=list, rest=tuple)
cpdef tuple _depth_first(object growth, object draws, object pick, Py_ssize_t root, bint full,
                         Py_ssize_t max_nodes)
