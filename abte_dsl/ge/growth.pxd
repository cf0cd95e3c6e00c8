cimport cython
from abte_dsl.ge.draws cimport Draws
from abte_dsl.ge.moves cimport Moves

@cython.final
cdef class Growth:
    cdef public object tables
    cdef public dict ids
    cdef public list rule, room, fits, deep, pushes, order, pairs
    cdef public Moves moves
    cdef readonly int[::1] count, first
    cdef public Py_ssize_t states

@cython.locals(texts=list, pairs=list, moves=Moves, exact=bint, stack=list, choices=list, out=list,
               expanded=Py_ssize_t, s=Py_ssize_t, slot=Py_ssize_t, n=Py_ssize_t, j=Py_ssize_t, m=Py_ssize_t,
               t=Py_ssize_t, a=Py_ssize_t, b=Py_ssize_t)
cpdef tuple _depth_first(Growth growth, Draws draws, object pick, Py_ssize_t root, bint full,
                         Py_ssize_t max_nodes)

@cython.locals(draws=Draws, c=Py_ssize_t, n=Py_ssize_t)
cpdef list encode(list choices, object rng, Py_ssize_t codon_size=*, double tail=*)
