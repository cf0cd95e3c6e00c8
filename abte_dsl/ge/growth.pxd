cimport cython
from abte_dsl.ge.draws cimport Draws

@cython.locals(texts=list, steps=list, exact=bint, stack=list, choices=list, out=list, expanded=Py_ssize_t,
               s=Py_ssize_t, n=Py_ssize_t, j=Py_ssize_t, moves=list, rest=tuple, lead=str, pair=tuple)
cpdef tuple _depth_first(object growth, Draws draws, object pick, Py_ssize_t root, bint full,
                         Py_ssize_t max_nodes)

@cython.locals(draws=Draws, c=Py_ssize_t, n=Py_ssize_t)
cpdef list encode(list choices, object rng, Py_ssize_t codon_size=*, double tail=*)
