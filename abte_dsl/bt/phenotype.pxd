cimport cython

@cython.locals(parts=list, stack=list, kids=list, outer=list, levels=list, depth=Py_ssize_t, count=Py_ssize_t,
               least=Py_ssize_t, most=Py_ssize_t, deepest=Py_ssize_t, width=Py_ssize_t, size=Py_ssize_t,
               here=Py_ssize_t)
cpdef tuple fold_compact(str text, dict tokens)
