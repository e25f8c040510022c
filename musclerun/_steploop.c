/* The step loop's control periods in C (musclerun.steploop).

   One control period, exactly as musclerun.simulate's Python periods do it:
   mj_step1 -> the /tf sample -> muscle lengths -> the neuron step -> the actuator
   controls -> the logged sample's state -> mj_step2 -> its applied forces -> the
   remaining physics steps -> the state check at the check periods.

   Every result is the Python loop's to the bit. The arithmetic of the neuron step is
   numpy's element by element (one IEEE operation per numpy call, in the same order; this
   file is compiled with -ffp-contract=off so that no multiply and add are fused), and the
   two operations whose rounding is a library's (tanh and the matrix-vector product) are
   numpy's own: the float64 inner loops of the ufuncs np.tanh and np.matmul, called with
   the arguments a ufunc call passes them (steploop.py checks once per process that they
   give the ufunc calls' bits). So a segment of periods runs without the GIL.

   MuJoCo is called through the function pointers of the library the mujoco package
   loaded; only struct fields of the header this file was compiled with are read, and
   steploop.py refuses the compiled loop when the library's version is another. */

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

_Static_assert(sizeof(void *) == sizeof(unsigned long long), "64-bit pointers");

typedef void (*step_fn)(const mjModel *, mjData *);
typedef void (*error_fn)(const char *);

/* numpy's inner loop of a ufunc (PyUFuncGenericFunction) */
typedef void (*ufunc_loop)(char **args, const Py_ssize_t *dimensions, const Py_ssize_t *steps,
                           void *data);

/* The head of numpy's PyUFuncObject (numpy/ufuncobject.h; these fields are the same in
   numpy 1.x and 2.x): the loops, one per type signature in `types`. */
typedef struct {
    PyObject_HEAD
    int nin, nout, nargs;
    int identity;
    ufunc_loop *functions;
    void **data;
    int ntypes;
    int reserved1;
    const char *name;
    const char *types;
} ufunc_head_t;

enum { NUMPY_DOUBLE = 12 }; /* NPY_DOUBLE */

typedef struct {
    ufunc_loop fn;
    void *data;
} loop_t;

/* The loop of `ufunc` (a numpy ufunc of `nargs` arguments) whose arguments are all
   float64; -1 with a Python error when there is none. */
static int double_loop(PyObject *ufunc, int nargs, loop_t *out) {
    if (strcmp(Py_TYPE(ufunc)->tp_name, "numpy.ufunc") != 0) {
        PyErr_SetString(PyExc_TypeError, "not a numpy ufunc");
        return -1;
    }
    const ufunc_head_t *u = (const ufunc_head_t *)ufunc;
    if (u->nargs != nargs || u->functions == NULL || u->types == NULL) {
        PyErr_Format(PyExc_ValueError, "ufunc %s: unexpected arguments", u->name);
        return -1;
    }
    for (int i = 0; i < u->ntypes; i++) {
        const char *t = u->types + (size_t)i * (size_t)nargs;
        int all = 1;
        for (int j = 0; j < nargs; j++) all &= t[j] == NUMPY_DOUBLE;
        if (all && u->functions[i] != NULL) {
            out->fn = u->functions[i];
            out->data = u->data != NULL ? u->data[i] : NULL;
            return 0;
        }
    }
    PyErr_Format(PyExc_ValueError, "ufunc %s has no float64 loop", u->name);
    return -1;
}

/* np.tanh(a, out=a) on n contiguous float64: the arguments the ufunc call passes */
static void tanh_inplace(const loop_t *tanh, double *a, Py_ssize_t n) {
    char *args[2] = {(char *)a, (char *)a};
    Py_ssize_t dims[1] = {n};
    Py_ssize_t steps[2] = {sizeof(double), sizeof(double)};
    tanh->fn(args, dims, steps, tanh->data);
}

/* np.matmul(M, v, out=o), M (n, n) with byte strides s0, s1, v and o contiguous (n,):
   the gufunc's loop with the outer count 1 and the missing column dimension of size 1 */
static void matvec(const loop_t *matmul, const double *M, Py_ssize_t s0, Py_ssize_t s1,
                   const double *v, double *o, Py_ssize_t n) {
    char *args[3] = {(char *)M, (char *)v, (char *)o};
    Py_ssize_t dims[4] = {1, n, n, 1};
    Py_ssize_t steps[9] = {0, 0, 0, s0, s1, sizeof(double), 0, sizeof(double), 0};
    matmul->fn(args, dims, steps, matmul->data);
}

typedef struct {
    Py_ssize_t col;      /* first column of the copy in a sample row */
    const double *src;   /* MjData array */
    const intptr_t *idx; /* gathered elements */
    Py_ssize_t count;
} gather_t;

typedef struct {
    step_fn step1, step2, step;
    error_fn *user_error; /* &mju_user_error of the library */
    const mjModel *m;
    mjData *d;
    Py_ssize_t n; /* muscles */
    /* controller (rows of NeuronController.state and its constants) */
    double *x, *b, *y, *s_rel, *target;
    const double *w_s, *w_y, *y_b, *decay, *db_gain, *half_a, *inv_span, *s_min;
    double *u, *tmp, *length;
    const intptr_t *tendon, *actuator;
    const double *mix; /* (n, n), byte strides mix_s0, mix_s1 */
    Py_ssize_t mix_s0, mix_s1;
    loop_t tanh, matmul;
    /* loop */
    long substeps, log_every, check_every, n_control;
    /* sampler: rows (batch, width) and times (batch,); rows == NULL without a log */
    double *rows, *times;
    Py_ssize_t width, batch;
    const double *ctrl_state; /* the 5 n values of the state block */
    Py_ssize_t ctrl_col, length_col;
    gather_t *state, *applied;
    Py_ssize_t n_state, n_applied;
    /* scene: xpos, xquat, xmat of every body, and the time; sc_t == NULL without /tf */
    long scene_every;
    Py_ssize_t scene_batch;
    double *sc_xpos, *sc_xquat, *sc_xmat, *sc_t;
    PyObject *keep; /* the Python objects behind every pointer above */
} plan_t;

static const char *CAPSULE = "musclerun._steploop.plan";

static void plan_free(PyObject *capsule) {
    plan_t *p = (plan_t *)PyCapsule_GetPointer(capsule, CAPSULE);
    if (p == NULL) return;
    free(p->state);
    free(p->applied);
    Py_XDECREF(p->keep);
    free(p);
}

static void *addr(PyObject *seq, Py_ssize_t i) {
    PyObject *item = PyTuple_GetItem(seq, i);
    if (item == NULL) return NULL;
    return PyLong_AsVoidPtr(item);
}

static int gathers(PyObject *seq, gather_t **out, Py_ssize_t *count) {
    /* seq: tuple of (col, src address, idx address, count) */
    if (!PyTuple_Check(seq)) {
        PyErr_SetString(PyExc_TypeError, "gathers must be a tuple");
        return -1;
    }
    Py_ssize_t k = PyTuple_GET_SIZE(seq);
    *count = k;
    *out = (gather_t *)calloc(k ? (size_t)k : 1, sizeof(gather_t));
    if (*out == NULL) {
        PyErr_NoMemory();
        return -1;
    }
    for (Py_ssize_t i = 0; i < k; i++) {
        gather_t *g = &(*out)[i];
        if (!PyArg_ParseTuple(PyTuple_GET_ITEM(seq, i), "nKKn", &g->col, &g->src, &g->idx,
                              &g->count))
            return -1;
    }
    return 0;
}

/* prepare(fns, md, ctrl_addrs, ufuncs, loop, sampler, scene, keep) -> capsule */
static PyObject *prepare(PyObject *self, PyObject *args) {
    PyObject *fns, *md, *ca, *co, *loop, *smp, *sc, *keep;
    if (!PyArg_ParseTuple(args, "O!O!O!O!O!O!O!O", &PyTuple_Type, &fns, &PyTuple_Type, &md,
                          &PyTuple_Type, &ca, &PyTuple_Type, &co, &PyTuple_Type, &loop,
                          &PyTuple_Type, &smp, &PyTuple_Type, &sc, &keep))
        return NULL;
    plan_t *p = (plan_t *)calloc(1, sizeof(plan_t));
    if (p == NULL) return PyErr_NoMemory();
    PyObject *capsule = PyCapsule_New(p, CAPSULE, plan_free);
    if (capsule == NULL) {
        free(p);
        return NULL;
    }
    Py_INCREF(keep);
    p->keep = keep;
    p->step1 = (step_fn)addr(fns, 0);
    p->step2 = (step_fn)addr(fns, 1);
    p->step = (step_fn)addr(fns, 2);
    p->user_error = (error_fn *)addr(fns, 3);
    p->m = (const mjModel *)addr(md, 0);
    p->d = (mjData *)addr(md, 1);
    if (PyTuple_GET_SIZE(ca) != 22 || PyTuple_GET_SIZE(co) != 2) {
        PyErr_SetString(PyExc_ValueError, "controller: 22 addresses and 2 ufuncs");
        goto fail;
    }
    p->n = PyLong_AsSsize_t(PyTuple_GET_ITEM(ca, 0));
    double **dst[] = {&p->x,     &p->b,      &p->y,    &p->s_rel, &p->target, (double **)&p->w_s,
                      (double **)&p->w_y,    (double **)&p->y_b,  (double **)&p->decay,
                      (double **)&p->db_gain, (double **)&p->half_a, (double **)&p->inv_span,
                      (double **)&p->s_min,  &p->u,   &p->tmp,   &p->length};
    for (int i = 0; i < 16; i++) *dst[i] = (double *)addr(ca, i + 1);
    p->tendon = (const intptr_t *)addr(ca, 17);
    p->actuator = (const intptr_t *)addr(ca, 18);
    p->mix = (const double *)addr(ca, 19);
    p->mix_s0 = PyLong_AsSsize_t(PyTuple_GET_ITEM(ca, 20));
    p->mix_s1 = PyLong_AsSsize_t(PyTuple_GET_ITEM(ca, 21));
    if (double_loop(PyTuple_GET_ITEM(co, 0), 2, &p->tanh) < 0 ||
        double_loop(PyTuple_GET_ITEM(co, 1), 3, &p->matmul) < 0)
        goto fail;
    if (!PyArg_ParseTuple(loop, "llll", &p->substeps, &p->log_every, &p->check_every,
                          &p->n_control))
        goto fail;
    PyObject *st, *ap;
    if (!PyArg_ParseTuple(smp, "KKnnKnnOO", &p->rows, &p->times, &p->width, &p->batch,
                          &p->ctrl_state, &p->ctrl_col, &p->length_col, &st, &ap))
        goto fail;
    if (gathers(st, &p->state, &p->n_state) < 0 || gathers(ap, &p->applied, &p->n_applied) < 0)
        goto fail;
    if (!PyArg_ParseTuple(sc, "lnKKKK", &p->scene_every, &p->scene_batch, &p->sc_xpos,
                          &p->sc_xquat, &p->sc_xmat, &p->sc_t))
        goto fail;
    if (PyErr_Occurred()) goto fail;
    return capsule;
fail:
    Py_DECREF(capsule);
    return NULL;
}

/* MuJoCo's errors (mju_error) inside run() jump back to run() of the same thread; outside
   run() they go to the handler that was installed before (the mujoco package's). The
   handler is installed once and stays. */
static _Thread_local jmp_buf error_jump;
static _Thread_local int in_run = 0;
static _Thread_local char error_text[1024];
static error_fn previous_error = NULL;
static error_fn *installed_in = NULL;

static void on_mujoco_error(const char *msg) {
    if (in_run) {
        snprintf(error_text, sizeof error_text, "%s", msg);
        longjmp(error_jump, 1);
    }
    if (previous_error != NULL) previous_error(msg);
}

static void install_error_handler(error_fn *user_error) {
    if (installed_in == user_error) return;
    previous_error = *user_error;
    *user_error = on_mujoco_error;
    installed_in = user_error;
}

/* The neuron step of NeuronController.step, operation by operation. */
static void neuron_step(plan_t *p) {
    const Py_ssize_t n = p->n;
    double *x = p->x, *b = p->b, *y = p->y, *u = p->u, *tmp = p->tmp;
    for (Py_ssize_t i = 0; i < n; i++) {
        double s_rel = p->length[i] - p->s_min[i];
        s_rel *= p->inv_span[i];
        p->s_rel[i] = s_rel;
        u[i] = p->w_s[i] * s_rel;
        tmp[i] = p->w_y[i] * y[i];
        u[i] += tmp[i];
        x[i] -= u[i];
        x[i] *= p->decay[i];
        x[i] += u[i];
        tmp[i] = y[i] - p->y_b[i];
        tmp[i] *= p->db_gain[i];
        b[i] += tmp[i];
        tmp[i] = x[i] - b[i];
        tmp[i] *= p->half_a[i];
    }
    tanh_inplace(&p->tanh, tmp, n); /* np.tanh(tmp, out=tmp) */
    for (Py_ssize_t i = 0; i < n; i++) {
        tmp[i] += 1.0;
        y[i] = tmp[i] * 0.5;
    }
    matvec(&p->matmul, p->mix, p->mix_s0, p->mix_s1, y, p->target, n); /* mix_span @ y */
    for (Py_ssize_t i = 0; i < n; i++) p->target[i] += p->s_min[i];
}

static void gather_into(double *row, const gather_t *g, Py_ssize_t count) {
    for (Py_ssize_t i = 0; i < count; i++) {
        double *out = row + g[i].col;
        const double *src = g[i].src;
        const intptr_t *idx = g[i].idx;
        for (Py_ssize_t j = 0; j < g[i].count; j++) out[j] = src[idx[j]];
    }
}

/* steploop.instability's test without its text: a MuJoCo warning, or NaN/Inf in qacc,
   x or b */
static int unstable(const plan_t *p) {
    long warnings = 0;
    for (int i = 0; i < mjNWARNING; i++) warnings += p->d->warning[i].number;
    if (warnings) return 1;
    for (int i = 0; i < p->m->nv; i++)
        if (!isfinite(p->d->qacc[i])) return 1;
    for (Py_ssize_t i = 0; i < p->n; i++)
        if (!isfinite(p->x[i]) || !isfinite(p->b[i])) return 1;
    return 0;
}

/* run(plan, k0, k1, rows_filled, scene_filled)
       -> (k_end, rows_filled, scene_filled, unstable, mujoco_error)

   Control periods k0 .. k1 - 1; stops after a check period that finds the state unstable
   (k_end is then that period + 1). The caller chooses k1 so that the sampler's and the
   scene's rows do not run out. A MuJoCo error (mju_error) stops in period k_end, with its
   text as mujoco_error (else None); the rows filled are complete samples. */
static PyObject *run(PyObject *self, PyObject *args) {
    PyObject *capsule;
    long k0, k1;
    Py_ssize_t r, s;
    if (!PyArg_ParseTuple(args, "Ollnn", &capsule, &k0, &k1, &r, &s)) return NULL;
    plan_t *p = (plan_t *)PyCapsule_GetPointer(capsule, CAPSULE);
    if (p == NULL) return NULL;
    const mjModel *m = p->m;
    mjData *d = p->d;
    const int nb = m->nbody;
    volatile long k = k0;
    volatile Py_ssize_t rows = r, scene = s;
    volatile int bad = 0;
    /* the whole segment runs without the GIL (another thread, such as the log's chunk
       writer, runs meanwhile) */
    PyThreadState *volatile released = NULL;
    install_error_handler(p->user_error);
    if (setjmp(error_jump)) { /* period k stopped: the samples taken so far are complete */
        in_run = 0;
        if (released != NULL) PyEval_RestoreThread(released);
        return Py_BuildValue("lnnis", (long)k, (Py_ssize_t)rows, (Py_ssize_t)scene, 0,
                             error_text);
    }
    in_run = 1;
    released = PyEval_SaveThread();
    for (; k < k1; k++) {
        p->step1(m, d);
        if (p->sc_t != NULL && k % p->scene_every == 0) {
            Py_ssize_t i = scene;
            memcpy(p->sc_xpos + i * nb * 3, d->xpos, sizeof(double) * nb * 3);
            memcpy(p->sc_xquat + i * nb * 4, d->xquat, sizeof(double) * nb * 4);
            memcpy(p->sc_xmat + i * nb * 9, d->xmat, sizeof(double) * nb * 9);
            p->sc_t[i] = d->time;
            scene = i + 1;
        }
        for (Py_ssize_t i = 0; i < p->n; i++) p->length[i] = d->ten_length[p->tendon[i]];
        neuron_step(p);
        for (Py_ssize_t i = 0; i < p->n; i++) d->ctrl[p->actuator[i]] = p->target[i];
        const int log_now = p->rows != NULL && k % p->log_every == 0;
        double *row = p->rows + rows * p->width;
        if (log_now) {
            p->times[rows] = d->time;
            memcpy(row + p->ctrl_col, p->ctrl_state, sizeof(double) * 5 * p->n);
            memcpy(row + p->length_col, p->length, sizeof(double) * p->n);
            gather_into(row, p->state, p->n_state);
        }
        p->step2(m, d);
        if (log_now) {
            gather_into(row, p->applied, p->n_applied);
            rows++;
        }
        for (long j = 1; j < p->substeps; j++) p->step(m, d);
        const int check = k % p->check_every == 0 || k == p->n_control - 1;
        if (check && unstable(p)) {
            bad = 1;
            k++;
            break;
        }
    }
    PyEval_RestoreThread(released);
    released = NULL;
    in_run = 0;
    return Py_BuildValue("lnniO", (long)k, (Py_ssize_t)rows, (Py_ssize_t)scene, (int)bad,
                         Py_None);
}

/* inner_ops(tanh, matmul, a, n, M, s0, s1, v, o): np.tanh(a, out=a) and
   np.matmul(M, v, out=o) through the inner loops the plans call (addresses of float64
   arrays; a, v, o contiguous (n,), M (n, n) with byte strides s0, s1), for steploop.py's
   check that they give the ufunc calls' bits */
static PyObject *inner_ops(PyObject *self, PyObject *args) {
    PyObject *tanh_u, *matmul_u;
    unsigned long long a, M, v, o;
    Py_ssize_t n, s0, s1;
    if (!PyArg_ParseTuple(args, "OOKnKnnKK", &tanh_u, &matmul_u, &a, &n, &M, &s0, &s1, &v, &o))
        return NULL;
    loop_t tanh, matmul;
    if (double_loop(tanh_u, 2, &tanh) < 0 || double_loop(matmul_u, 3, &matmul) < 0) return NULL;
    tanh_inplace(&tanh, (double *)a, n);
    matvec(&matmul, (const double *)M, s0, s1, (const double *)v, (double *)o, n);
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"prepare", prepare, METH_VARARGS, "A plan of the step loop for run()."},
    {"inner_ops", inner_ops, METH_VARARGS, "numpy's tanh and matmul inner loops, once."},
    {"run", run, METH_VARARGS, "Control periods k0 .. k1 - 1 of a plan."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_steploop", "The step loop's control periods in C.", -1, methods,
};

#ifndef MUSCLERUN_SOURCE_SHA256 /* setup.py defines it: the SHA-256 of this file */
#define MUSCLERUN_SOURCE_SHA256 ""
#endif

PyMODINIT_FUNC PyInit__steploop(void) {
    PyObject *mod = PyModule_Create(&module);
    if (mod == NULL) return NULL;
    if (PyModule_AddIntConstant(mod, "MJVERSION_HEADER", mjVERSION_HEADER) < 0 ||
        PyModule_AddStringConstant(mod, "SOURCE_SHA256", MUSCLERUN_SOURCE_SHA256) < 0) {
        Py_DECREF(mod);
        return NULL;
    }
    return mod;
}
