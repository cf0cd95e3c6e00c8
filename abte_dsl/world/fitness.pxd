cimport cython
from abte_dsl.world.rescue cimport Agent, World

cpdef double eq14(object config, double distance, double time, double width, double depth, double unfinished)
cpdef tuple finished(list states)
@cython.locals(agent=Agent, credit=double)
cpdef double unfinished(World world, Py_ssize_t done)
cpdef double value(object config, Agent agent, tuple dims, double left)
cpdef double score(object config, World world, tuple dims)
