cimport cython
from abte_dsl.ge.draws cimport Draws

@cython.locals(best=object, rival=object)
cpdef object _tournament(Draws draws, object population, Py_ssize_t size)
@cython.locals(scale=double, sites=list, i=Py_ssize_t)
cpdef list _geometric_sites(Draws draws, double p, Py_ssize_t bound)
@cython.locals(ca=Py_ssize_t, cb=Py_ssize_t)
cpdef list _one_point(Draws draws, tuple ga, tuple gb, Py_ssize_t ba, Py_ssize_t bb, bint fixed)
cpdef double _mean(list values) except? -1.0
cpdef Py_ssize_t _size(str phenotype, bint tree) except -1

cdef class _Engine:  # not final: bench/ge.py runs its straightforward parts in a subclass
    cdef public object mapper, fitness, config, rng, executor
    cdef public bint tree
    cdef public Draws draws
    cdef public dict cache, sizes, subtrees
    cdef public Py_ssize_t evaluations, hits

    cpdef object _derive(self, str method, Py_ssize_t target, set seen)
    cpdef object select(self, list population)
    cpdef list cross(self, object a, object b)
    cpdef Py_ssize_t _bound(self, object ind) except -1
    @cython.locals(out=list, i=Py_ssize_t)
    cpdef object mutate(self, tuple genome, Py_ssize_t bound)
