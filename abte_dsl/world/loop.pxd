cimport cython
from abte_dsl.world.rescue cimport Agent

@cython.locals(stop_level=double, max_failures=Py_ssize_t, max_ticks=Py_ssize_t, claiming=bint,
               failures=Py_ssize_t, tick=Py_ssize_t, failed=bint, after=tuple)
cpdef tuple _memoryless(Agent agent, object tick_once, object config, tuple before)
