cimport cython

@cython.locals(parts=list, stack=list, kids=list, outer=list, levels=list, depth=Py_ssize_t, count=Py_ssize_t,
               least=Py_ssize_t)
cpdef tuple fold_compact(str text, dict tokens)
