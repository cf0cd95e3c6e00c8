cimport cython

@cython.locals(alts=list, counts=list, texts=list, reach=list, stack=list, out=list, top=Py_ssize_t,
               i=Py_ssize_t, wraps=Py_ssize_t, n=Py_ssize_t, s=Py_ssize_t, k=Py_ssize_t,
               far=Py_ssize_t, codon=Py_ssize_t, moves=list, rest=tuple, lead=str)
cpdef tuple _map(object x, object genome, Py_ssize_t max_tree, Py_ssize_t wraps_left)
