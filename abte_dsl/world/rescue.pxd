cimport cython
from abte_dsl.command cimport cost

cdef Py_ssize_t _IDLE, _EXECUTED

cdef class Terrain:
    cdef public object map, _fields, _by_added
    cdef public Py_ssize_t columns
    cdef public bytearray free
    cdef public tuple rects, added, _initial

    @cython.locals(stop=Py_ssize_t, x_min=Py_ssize_t, x_max=Py_ssize_t, y_min=Py_ssize_t, y_max=Py_ssize_t)
    cpdef Py_ssize_t stop_x(self, Py_ssize_t x0, Py_ssize_t x1, Py_ssize_t y)
    @cython.locals(stop=Py_ssize_t, x_min=Py_ssize_t, x_max=Py_ssize_t, y_min=Py_ssize_t, y_max=Py_ssize_t)
    cpdef Py_ssize_t stop_y(self, Py_ssize_t y0, Py_ssize_t y1, Py_ssize_t x)
    @cython.locals(i=Py_ssize_t)
    cpdef Py_ssize_t path_length(self, Py_ssize_t x, Py_ssize_t y, Py_ssize_t tx, Py_ssize_t ty) except? -2
    @cython.locals(best=Py_ssize_t, cols=Py_ssize_t, size=Py_ssize_t, x=Py_ssize_t, j=Py_ssize_t, k=Py_ssize_t,
                   steps=dict)
    cpdef Py_ssize_t _walk_out(self, object dist, object queue, Py_ssize_t i) except? -2
    @cython.locals(cols=Py_ssize_t, free=bytearray, size=Py_ssize_t, i=Py_ssize_t, d=cython.int, x=Py_ssize_t,
                   j=Py_ssize_t, distances="int[:]")
    cpdef _search(self, object dist, object queue, Py_ssize_t goal)

cdef class Agent

cdef class World:
    cdef public Terrain terrain
    cdef public object map, tasks, task_index, type_names, agents, agent_index, plugins, elements, states, future, hidden_by
    cdef public tuple _initial_state, _initial_owner, parts, ticking, trials, completions
    cdef public list revealed
    cdef public list task_x, task_y, task_type, task_limit, state, owner
    cdef public Py_ssize_t changes
    cdef public bint claiming

    @cython.locals(agent=Agent)
    cpdef reset(self)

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
    cpdef reset(self)
    cpdef bint work_done(self) except -1
    cpdef bint affordable(self, Py_ssize_t t) except -1
    cpdef bint _move(self, Py_ssize_t x, Py_ssize_t y, double distance) except -1
    cpdef bint walk_to(self, Py_ssize_t x, Py_ssize_t y) except -1
    cpdef object _drop(self, Py_ssize_t t, str why)
    @cython.locals(best=Py_ssize_t, best_d=double, d=double, t=Py_ssize_t, s=Py_ssize_t, w=World)
    cpdef Py_ssize_t _nearest_idle(self) except? -2
    cpdef object check_state(self)
    @cython.locals(t=Py_ssize_t)
    cpdef object get_tasks(self)
    @cython.locals(t=Py_ssize_t, tx=Py_ssize_t, ty=Py_ssize_t, x=Py_ssize_t, y=Py_ssize_t, steps=Py_ssize_t,
                   terrain=Terrain, blocked=bint)
    cpdef object move_to_task(self)
    @cython.locals(t=Py_ssize_t, tx=Py_ssize_t, ty=Py_ssize_t, length=Py_ssize_t)
    cpdef object avoid_obstacle(self)
    cpdef object is_blocked(self)
    @cython.locals(t=Py_ssize_t)
    cpdef object reach_location(self)
    @cython.locals(t=Py_ssize_t, w=World, energy=double)
    cpdef object execute(self)
    cpdef bint _failed(self, Py_ssize_t t) except -1
