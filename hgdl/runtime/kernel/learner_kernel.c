/* The on-line learner's compiled step (thesis 5.7 for one sample function, driven from outside):
 * a CPython extension type, OneRun, whose methods are hgdl.runtime.single_run.SingleRun's
 * (choose_algorithm, derive_production, update_event, update_subset) for a machine whose two
 * stages learn by the thesis's scheme, computed by the step functions the table-driven kernel
 * uses (hlsa_steps.h: one definition of each equation), so the learner gives the lockstep
 * simulation's and the numpy path's bits:
 *   step 4    one production of the derivation, choice by inverse CDF (choose_by_cdf);
 *   step 5(a) the algorithm's choice by inverse CDF;
 *   step 5(c) the observation (7.2)/(6.10) with Fu's running mean (6.2.1), J of (5.19), delta of
 *             (5.22) and p by (5.20);
 *   steps 6-7 direct observation of the task verdict, the production estimates (5.1)-(5.5),
 *             J of (5.23), delta of (5.26) and p by (5.24).
 * The learning state is the HLSA's arrays of one run, read and written in place through pointers
 * resolved once (OneRun holds a reference to every array it points into), so snapshots, state
 * files and change detection see the same arrays.  Build with -ffp-contract=off.
 *
 * A CPython extension rather than a ctypes library: a ctypes call with four arguments costs
 * about 3.4 us on the project's machine, a METH_FASTCALL method about 0.1 us, and an episode
 * makes about a dozen of them (docs/performance.md, "The on-line learner").
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>
#include <math.h>

#include "hlsa_steps.h"

enum dimension {
    N_STATES, N_NONTERMINALS, POSITIONS, BOTTOM_SIZE, BOTTOM_WIDTH, TOP_SIZE,
    TOP_WIDTH, BOTTOM_ACCELERATES, TOP_ACCELERATES,
    N_DIMENSIONS
};

enum pointer {
    /* the grammar */
    SUBSET_AUTOMATON, SUBSET_PRODUCTIONS, PRODUCTION_NEXT,
    /* the bottom stage's constants */
    B_ACTIONS, B_MASK, B_COST, B_INITIAL, B_PRIOR, B_CONFIDENCE, B_FORGET_R, B_FORGET_P,
    B_ACCELERATION,
    /* the top stage's constants */
    T_ACTIONS, T_MASK, T_INITIAL, T_PRIOR, T_CONFIDENCE, T_FORGET_R, T_FORGET_P, T_ACCELERATION,
    T_EVENT_AUTOMATA, T_EMPTY, T_DIRECT,
    /* the learning state of run 0, updated in place */
    B_P, B_RELIABILITY, B_MEAN, B_OBSERVATIONS, B_UPDATES,
    T_P, T_RELIABILITY, T_MEAN, T_OBSERVATIONS, T_UPDATES,
    /* scratch: BOTTOM_WIDTH + 2 POSITIONS + TOP_WIDTH doubles */
    SCRATCH,
    N_POINTERS
};

typedef struct {
    PyObject_HEAD
    PyObject *keep; /* the arrays pointed into */
    int64_t dim[N_DIMENSIONS];
    void *ptr[N_POINTERS];
} OneRun;

static void OneRun_dealloc(OneRun *self)
{
    Py_XDECREF(self->keep);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

/* OneRun(dimensions, pointers, keep): tuples of Python integers in the order of the enums above
 * (pointers are addresses of C-contiguous arrays of the documented types, never null); keep is
 * any object holding those arrays alive. */
static int OneRun_init(OneRun *self, PyObject *args, PyObject *kwargs)
{
    PyObject *dims, *ptrs, *keep;
    if (!PyArg_ParseTuple(args, "O!O!O", &PyTuple_Type, &dims, &PyTuple_Type, &ptrs, &keep)) {
        return -1;
    }
    if (PyTuple_GET_SIZE(dims) != N_DIMENSIONS || PyTuple_GET_SIZE(ptrs) != N_POINTERS) {
        PyErr_SetString(PyExc_ValueError, "OneRun: wrong number of dimensions or pointers");
        return -1;
    }
    for (Py_ssize_t i = 0; i < N_DIMENSIONS; i++) {
        self->dim[i] = PyLong_AsLongLong(PyTuple_GET_ITEM(dims, i));
        if (self->dim[i] < 0) {
            if (!PyErr_Occurred()) {
                PyErr_SetString(PyExc_ValueError, "OneRun: a negative dimension");
            }
            return -1;
        }
    }
    for (Py_ssize_t i = 0; i < N_POINTERS; i++) {
        self->ptr[i] = PyLong_AsVoidPtr(PyTuple_GET_ITEM(ptrs, i));
        if (self->ptr[i] == NULL) {
            if (!PyErr_Occurred()) {
                PyErr_SetString(PyExc_ValueError, "OneRun: a null pointer");
            }
            return -1;
        }
    }
    Py_INCREF(keep);
    Py_XSETREF(self->keep, keep);
    return 0;
}

/* An index argument in [0, bound), or -1 with an exception set. */
static int64_t index_arg(PyObject *value, int64_t bound, const char *what)
{
    int64_t i = PyLong_AsLongLong(value);
    if (i == -1 && PyErr_Occurred()) {
        return -1;
    }
    if (i < 0 || i >= bound) {
        PyErr_Format(PyExc_IndexError, "OneRun: %s %lld out of range", what, (long long)i);
        return -1;
    }
    return i;
}

static int check_args(Py_ssize_t nargs, Py_ssize_t want, const char *name)
{
    if (nargs != want) {
        PyErr_Format(PyExc_TypeError, "OneRun.%s takes %zd arguments", name, want);
        return -1;
    }
    return 0;
}

/* choose_algorithm(runs, automaton, u): step 5(a), the algorithm's slot. */
static PyObject *OneRun_choose_algorithm(OneRun *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (check_args(nargs, 3, "choose_algorithm")) {
        return NULL;
    }
    const int64_t KB = self->dim[BOTTOM_WIDTH];
    int64_t a = index_arg(args[1], self->dim[BOTTOM_SIZE], "bottom automaton");
    if (a < 0) {
        return NULL;
    }
    double u = PyFloat_AsDouble(args[2]);
    if (u == -1.0 && PyErr_Occurred()) {
        return NULL;
    }
    const int64_t *actions = self->ptr[B_ACTIONS];
    const double *p = self->ptr[B_P];
    return PyLong_FromLongLong(choose_by_cdf(p + a * KB, KB, u, actions[a]));
}

/* derive_production(runs, nonterminal, state, u): one production of step 4, as the tuple
 * (top automaton, slot, production, next nonterminal or -1). */
static PyObject *OneRun_derive_production(OneRun *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (check_args(nargs, 4, "derive_production")) {
        return NULL;
    }
    const int64_t S = self->dim[N_STATES], KT = self->dim[TOP_WIDTH];
    int64_t nt = index_arg(args[1], self->dim[N_NONTERMINALS], "nonterminal");
    if (nt < 0) {
        return NULL;
    }
    int64_t x = index_arg(args[2], S, "state");
    if (x < 0) {
        return NULL;
    }
    double u = PyFloat_AsDouble(args[3]);
    if (u == -1.0 && PyErr_Occurred()) {
        return NULL;
    }
    const int64_t *subset_automaton = self->ptr[SUBSET_AUTOMATON];
    const int64_t *subset_productions = self->ptr[SUBSET_PRODUCTIONS];
    const int64_t *production_next = self->ptr[PRODUCTION_NEXT];
    const int64_t *actions = self->ptr[T_ACTIONS];
    const double *p = self->ptr[T_P];
    int64_t a = subset_automaton[nt * S + x];
    if (a < 0) {
        PyErr_SetString(PyExc_IndexError, "OneRun: no top automaton for this nonterminal");
        return NULL;
    }
    int64_t k = choose_by_cdf(p + a * KT, KT, u, actions[a]);
    int64_t pid = subset_productions[nt * KT + k];
    return Py_BuildValue("(LLLL)", (long long)a, (long long)k, (long long)pid,
                         (long long)production_next[pid]);
}

/* update_event(runs, automaton, algorithm, y): step 5(c), as hlsa_kernel.c's step 5 does it. */
static PyObject *OneRun_update_event(OneRun *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (check_args(nargs, 4, "update_event")) {
        return NULL;
    }
    const int64_t KB = self->dim[BOTTOM_WIDTH];
    int64_t a = index_arg(args[1], self->dim[BOTTOM_SIZE], "bottom automaton");
    if (a < 0) {
        return NULL;
    }
    int64_t alg = index_arg(args[2], KB, "algorithm");
    if (alg < 0) {
        return NULL;
    }
    double y = PyFloat_AsDouble(args[3]);
    if (y == -1.0 && PyErr_Occurred()) {
        return NULL;
    }
    void *const *ptr = self->ptr;
    const int64_t *b_actions = ptr[B_ACTIONS];
    const double *b_cost = ptr[B_COST];
    const uint8_t *b_acceleration = ptr[B_ACCELERATION];
    const double *b_prior = ptr[B_PRIOR], *b_confidence = ptr[B_CONFIDENCE];
    const double *b_forget_r = ptr[B_FORGET_R], *b_forget_p = ptr[B_FORGET_P];
    double *b_rel = ptr[B_RELIABILITY], *b_upd = ptr[B_UPDATES], *row = ptr[SCRATCH];
    const int64_t at = a * KB;
    observe(b_rel, ptr[B_MEAN], ptr[B_OBSERVATIONS], at + alg, y,
            (int)self->dim[BOTTOM_ACCELERATES], b_acceleration[a], b_prior[at + alg],
            b_confidence[at + alg], b_forget_r[a]);
    reinforce_event((double *)ptr[B_P] + at, b_rel + at, b_cost + at,
                    (const uint8_t *)ptr[B_MASK] + at, (const double *)ptr[B_INITIAL] + at,
                    b_upd + a, b_actions[a], KB, b_forget_p[a], row);
    Py_RETURN_NONE;
}

/* update_subset(runs, automaton, slot, y_task): steps 6-7 for one expanded subset, as
 * hlsa_kernel.c's steps 6-7 do it for one run. */
static PyObject *OneRun_update_subset(OneRun *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (check_args(nargs, 4, "update_subset")) {
        return NULL;
    }
    const int64_t KT = self->dim[TOP_WIDTH], KB = self->dim[BOTTOM_WIDTH];
    const int64_t LP = self->dim[POSITIONS];
    int64_t a = index_arg(args[1], self->dim[TOP_SIZE], "top automaton");
    if (a < 0) {
        return NULL;
    }
    int64_t k_slot = index_arg(args[2], KT, "slot");
    if (k_slot < 0) {
        return NULL;
    }
    double y = PyFloat_AsDouble(args[3]);
    if (y == -1.0 && PyErr_Occurred()) {
        return NULL;
    }
    void *const *ptr = self->ptr;
    const int64_t *t_actions = ptr[T_ACTIONS];
    const uint8_t *t_direct = ptr[T_DIRECT], *t_acceleration = ptr[T_ACCELERATION];
    const double *t_prior = ptr[T_PRIOR], *t_confidence = ptr[T_CONFIDENCE];
    const double *t_forget_r = ptr[T_FORGET_R], *t_empty = ptr[T_EMPTY];
    const int64_t *t_event_automata = ptr[T_EVENT_AUTOMATA];
    const double *b_p = ptr[B_P], *b_rel = ptr[B_RELIABILITY], *b_cost = ptr[B_COST];
    double *t_rel = ptr[T_RELIABILITY], *t_upd = ptr[T_UPDATES];
    double *row = ptr[SCRATCH], *r_ev = row + KB, *c_ev = row + KB + LP;
    double *j = row + KB + 2 * LP;
    const int64_t at = a * KT;
    if (t_direct[a]) {
        observe(t_rel, ptr[T_MEAN], ptr[T_OBSERVATIONS], at + k_slot, y,
                (int)self->dim[TOP_ACCELERATES], t_acceleration[a], t_prior[at + k_slot],
                t_confidence[at + k_slot], t_forget_r[a]);
    }
    if (t_actions[a] == 1) {
        t_upd[a] = t_upd[a] + 1;
        Py_RETURN_NONE;
    }
    production_costs(j, t_event_automata + at * LP, KT, LP, b_p, b_rel, b_cost, KB, t_empty[a],
                     t_direct[a] ? t_rel + at : NULL, row, r_ev, c_ev); /* (5.1)-(5.5), (5.23) */
    double k = t_upd[a];
    reinforce((double *)ptr[T_P] + at, j, (const uint8_t *)ptr[T_MASK] + at,
              (const double *)ptr[T_INITIAL] + at, KT, k, ((const double *)ptr[T_FORGET_P])[a]);
    t_upd[a] = k + 1;
    Py_RETURN_NONE;
}

static PyMethodDef OneRun_methods[] = {
    {"choose_algorithm", (PyCFunction)(void (*)(void))OneRun_choose_algorithm, METH_FASTCALL,
     "choose_algorithm(runs, automaton, u): step 5(a), the chosen algorithm's slot"},
    {"derive_production", (PyCFunction)(void (*)(void))OneRun_derive_production, METH_FASTCALL,
     "derive_production(runs, nonterminal, state, u): (automaton, slot, production, next)"},
    {"update_event", (PyCFunction)(void (*)(void))OneRun_update_event, METH_FASTCALL,
     "update_event(runs, automaton, algorithm, y): step 5(c)"},
    {"update_subset", (PyCFunction)(void (*)(void))OneRun_update_subset, METH_FASTCALL,
     "update_subset(runs, automaton, slot, y_task): steps 6-7 for one expanded subset"},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject OneRunType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "learner_kernel.OneRun",
    .tp_doc = "The thesis scheme's one-run step on a learner's arrays (hgdl.runtime.kernel.learner)",
    .tp_basicsize = sizeof(OneRun),
    .tp_itemsize = 0,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)OneRun_init,
    .tp_dealloc = (destructor)OneRun_dealloc,
    .tp_methods = OneRun_methods,
};

static struct PyModuleDef learner_module = {
    PyModuleDef_HEAD_INIT, "learner_kernel",
    "The on-line learner's compiled step (hgdl.runtime.kernel.learner)", -1, NULL,
};

PyMODINIT_FUNC PyInit_learner_kernel(void)
{
    if (PyType_Ready(&OneRunType) < 0) {
        return NULL;
    }
    PyObject *module = PyModule_Create(&learner_module);
    if (module == NULL) {
        return NULL;
    }
    Py_INCREF(&OneRunType);
    if (PyModule_AddObject(module, "OneRun", (PyObject *)&OneRunType) < 0) {
        Py_DECREF(&OneRunType);
        Py_DECREF(module);
        return NULL;
    }
    return module;
}
