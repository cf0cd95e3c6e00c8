cimport cython
from abte_dsl.ge.moves cimport Moves

@cython.final
cdef class Expansions:
    cdef public object tables, limits
    cdef public dict ids, terminal_ids
    cdef public list place, texts
    cdef public Moves moves
    cdef public Py_ssize_t root, states
    cdef readonly int[::1] counts, first, reach, stack

@cython.final
cdef class Mapper:
    cdef public object grammar, limits, tables, period
    cdef public Expansions expansions
    cdef public dict children
    cdef public Py_ssize_t wide

    cpdef tuple map(self, object genome)

@cython.locals(moves=Moves, texts=list, counts="int[::1]", first="int[::1]", reach="int[::1]", rest="int[::1]",
               stack="int[::1]", lead="int[::1]", then="int[::1]", rest_from="int[::1]", rest_to="int[::1]",
               out=list, top=Py_ssize_t, i=Py_ssize_t, wraps=Py_ssize_t, n=Py_ssize_t, s=Py_ssize_t,
               k=Py_ssize_t, m=Py_ssize_t, t=Py_ssize_t, a=Py_ssize_t, b=Py_ssize_t, size=Py_ssize_t,
               codon=Py_ssize_t)
cpdef tuple _map(Expansions x, tuple genome, Py_ssize_t max_tree, Py_ssize_t wraps_left)
