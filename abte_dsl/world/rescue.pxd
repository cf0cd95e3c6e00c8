cimport cython

cdef class World:
    cdef public object map, terrain, tasks, task_index, type_names, agents, agent_index
    cdef public tuple _initial_state, _initial_owner
    cdef public list task_x, task_y, task_type, task_limit, state, owner
    cdef public Py_ssize_t changes
    cdef public bint claiming

cdef class Agent:
    cdef public World world
    cdef public object robot, notes, _no_drops
    cdef public list queue, exec_energy, exec_time
    cdef public bytearray dropped
    cdef public Py_ssize_t index, x, y, current, head
    cdef public double e0, speed, factor, check_level, energy, clock, distance
    cdef public str current_type
    cdef public bint blocked

    cpdef bint pending(self, Py_ssize_t t)
    @cython.locals(queue=list, state=list, owner=list, dropped=bytearray, head=Py_ssize_t, me=Py_ssize_t, t=Py_ssize_t)
    cpdef Py_ssize_t next_allocated(self)
    cpdef tuple mark(self)
