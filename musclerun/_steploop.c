/* The step loop's control periods in C (musclerun.steploop).

   One control period, exactly as musclerun.steploop's Python periods do it:
   mj_step1 -> the /tf sample -> muscle lengths -> the neuron step -> the actuator
   controls -> the logged sample's state -> mj_step2 -> its applied forces -> the
   remaining physics steps -> the state check at the check periods.

   Every result is the Python loop's to the bit: the neuron step is the arithmetic of
   NeuronController.step (musclerun/neuron.py), one IEEE operation per numpy operation, in
   the same order (this file is compiled with -ffp-contract=off, so no multiply and add
   are fused); its tanh is the C library's, which Python's math.tanh calls too, and the
   coupling's sum is over the nonzero entries in a fixed order. So a segment of periods
   runs without the GIL.

   Every array is read by name from the plan's dict through Python's buffer protocol, and
   checked there: its element type, its shape, and for MuJoCo's arrays that it lies in the
   mjData's buffer (a view, not a copy). The neuron's parameters are the fields that
   neuron_parameters.h names (setup.py writes it from musclerun/neuron_parameters.py).

   MuJoCo is called through the function pointers of the library the mujoco package
   loaded; only struct fields of the header this file was compiled with are read, and
   steploop.py refuses the compiled loop when the library's version is another. MuJoCo's
   errors reach run() through its public log handler (mju_setLogHandler). */

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

#include "neuron_parameters.h"

_Static_assert(sizeof(void *) == sizeof(unsigned long long), "64-bit pointers");
_Static_assert(sizeof(intptr_t) == 8, "64-bit indices");

typedef void (*step_fn)(const mjModel *, mjData *);
typedef mjfLogHandler (*set_handler_fn)(mjfLogHandler);

/* The controller's arrays of shape (n,), by their names in NeuronController.arrays():
   the rows the step writes (state and work), and the ones it only reads (the neuron
   parameters and the update's constants). */
#define CONTROLLER_ROWS(X) X(x) X(b) X(y) X(s_rel) X(target) X(u) X(tmp)
#define CONTROLLER_CONSTANTS(X)                                                             \
    NEURON_PARAMETERS(X) X(decay) X(db_gain) X(half_a) X(inv_span) X(s_min)

#define NAME(field) #field,
static const char *CONTROLLER_NAMES[] = {
    CONTROLLER_ROWS(NAME) CONTROLLER_CONSTANTS(NAME) "mix_value", "mix_column"};
#undef NAME
enum { N_CONTROLLER = sizeof CONTROLLER_NAMES / sizeof CONTROLLER_NAMES[0] };

typedef struct {
#define ROW(field) double *field;
#define CONSTANT(field) const double *field;
    CONTROLLER_ROWS(ROW)
    CONTROLLER_CONSTANTS(CONSTANT)
#undef ROW
#undef CONSTANT
    const double *mix_value;    /* (k, n): entry j of every row's nonzeros */
    const intptr_t *mix_column; /* (k, n): its column */
    Py_ssize_t n, k;
} controller_t;

typedef struct {
    Py_ssize_t col;      /* first column of the copy in a sample row */
    const double *src;   /* MjData array */
    const intptr_t *idx; /* gathered elements */
    Py_ssize_t count;
} gather_t;

enum { MAX_VIEWS = 256 };

typedef struct {
    step_fn step1, step2, step;
    set_handler_fn set_log_handler;
    const mjModel *m;
    mjData *d;
    controller_t c;
    double *length;                   /* (n,) muscle lengths of this period */
    const intptr_t *tendon, *actuator; /* (n,) */
    /* loop */
    long substeps, log_every, check_every, n_control;
    /* sampler: rows (batch, width) and times (batch,); rows == NULL without a log */
    double *rows, *times;
    Py_ssize_t width, batch;
    const double *ctrl_state; /* the (5, n) state block */
    Py_ssize_t ctrl_col, length_col;
    gather_t *state, *applied;
    Py_ssize_t n_state, n_applied;
    /* scene: xpos, xquat, xmat of every body, and the time; sc_t == NULL without /tf */
    long scene_every;
    Py_ssize_t scene_batch;
    double *sc_xpos, *sc_xquat, *sc_xmat, *sc_t;
    /* the buffers behind every pointer above (released with the plan) */
    Py_buffer views[MAX_VIEWS];
    int n_views;
} plan_t;

static const char *CAPSULE = "musclerun._steploop.plan";

static void plan_free(PyObject *capsule) {
    plan_t *p = (plan_t *)PyCapsule_GetPointer(capsule, CAPSULE);
    if (p == NULL) return;
    for (int i = 0; i < p->n_views; i++) PyBuffer_Release(&p->views[i]);
    free(p->state);
    free(p->applied);
    free(p);
}

/* The plan's entry `name`; NULL with a KeyError when it is missing. */
static PyObject *entry(PyObject *plan, const char *name) {
    PyObject *item = PyDict_GetItemString(plan, name); /* borrowed */
    if (item == NULL && !PyErr_Occurred())
        PyErr_Format(PyExc_KeyError, "the step loop's plan has no '%s'", name);
    return item;
}

static int integer(PyObject *plan, const char *name, long *out) {
    PyObject *item = entry(plan, name);
    if (item == NULL) return -1;
    *out = PyLong_AsLong(item);
    return (*out == -1 && PyErr_Occurred()) ? -1 : 0;
}

/* The buffer of `obj` as C-contiguous elements of 8 bytes, float64 ('d') or signed
   integer ('i'), with `ndim` dimensions of the sizes `shape` (-1: any size); NULL with a
   ValueError naming `name` otherwise. The view is kept until the plan is freed. */
static void *view_of(plan_t *p, PyObject *obj, const char *name, char kind, int writable,
                     int ndim, const Py_ssize_t *shape) {
    if (p->n_views >= MAX_VIEWS) {
        PyErr_SetString(PyExc_ValueError, "the step loop's plan has too many arrays");
        return NULL;
    }
    Py_buffer *v = &p->views[p->n_views];
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, v, flags) < 0) {
        PyErr_Clear();
        PyErr_Format(PyExc_ValueError, "'%s': not a C-contiguous%s array", name,
                     writable ? " writable" : "");
        return NULL;
    }
    p->n_views++;
    const char *f = v->format != NULL ? v->format : "B";
    if (*f == '<' || *f == '=' || *f == '@') f++;
    int type_ok = v->itemsize == 8 && f[1] == '\0' &&
                  (kind == 'd' ? f[0] == 'd' : (f[0] == 'l' || f[0] == 'q'));
    if (!type_ok) {
        PyErr_Format(PyExc_ValueError, "'%s': expected %s elements, got format '%s'", name,
                     kind == 'd' ? "float64" : "int64", v->format ? v->format : "B");
        return NULL;
    }
    if (v->ndim != ndim) {
        PyErr_Format(PyExc_ValueError, "'%s': expected %d dimensions, got %d", name, ndim,
                     v->ndim);
        return NULL;
    }
    for (int i = 0; i < ndim; i++) {
        if (shape[i] >= 0 && v->shape[i] != shape[i]) {
            PyErr_Format(PyExc_ValueError, "'%s': dimension %d is %zd, expected %zd", name, i,
                         v->shape[i], shape[i]);
            return NULL;
        }
    }
    return v->buf;
}

/* The plan's array `name` (see view_of). */
static void *array(plan_t *p, PyObject *plan, const char *name, char kind, int writable,
                   int ndim, Py_ssize_t d0, Py_ssize_t d1, Py_ssize_t d2) {
    PyObject *obj = entry(plan, name);
    if (obj == NULL) return NULL;
    const Py_ssize_t shape[3] = {d0, d1, d2};
    return view_of(p, obj, name, kind, writable, ndim, shape);
}

static int controller(plan_t *p, PyObject *arrays, Py_ssize_t n) {
    controller_t *c = &p->c;
    if (!PyDict_Check(arrays) || PyDict_Size(arrays) != N_CONTROLLER) {
        PyErr_Format(PyExc_ValueError,
                     "the controller's arrays are not the %d this loop was built for",
                     (int)N_CONTROLLER);
        return -1;
    }
    c->n = n;
#define ROW(field)                                                                           \
    if ((c->field = (double *)array(p, arrays, #field, 'd', 1, 1, n, 0, 0)) == NULL) return -1;
#define CONSTANT(field)                                                                      \
    if ((c->field = (const double *)array(p, arrays, #field, 'd', 0, 1, n, 0, 0)) == NULL)    \
        return -1;
    CONTROLLER_ROWS(ROW)
    CONTROLLER_CONSTANTS(CONSTANT)
#undef ROW
#undef CONSTANT
    c->mix_value = (const double *)array(p, arrays, "mix_value", 'd', 0, 2, -1, n, 0);
    if (c->mix_value == NULL) return -1;
    c->k = p->views[p->n_views - 1].shape[0];
    c->mix_column = (const intptr_t *)array(p, arrays, "mix_column", 'i', 0, 2, c->k, n, 0);
    if (c->mix_column == NULL) return -1;
    for (Py_ssize_t i = 0; i < c->k * n; i++) {
        if (c->mix_column[i] < 0 || c->mix_column[i] >= n) {
            PyErr_SetString(PyExc_ValueError, "'mix_column': a column out of range");
            return -1;
        }
    }
    return 0;
}

/* A gather's source must be an array of this mjData (a view of its buffer, not a copy),
   and every gathered element must lie in it. */
static int in_data(const plan_t *p, const Py_buffer *v, const intptr_t *idx, Py_ssize_t count,
                   const char *name) {
    const char *lo = (const char *)p->d->buffer, *hi = lo + p->d->nbuffer;
    const char *a = (const char *)v->buf;
    if (a < lo || a + v->len > hi) {
        PyErr_Format(PyExc_ValueError, "'%s': a gather's source is not an array of the mjData",
                     name);
        return -1;
    }
    Py_ssize_t size = v->len / 8;
    for (Py_ssize_t j = 0; j < count; j++) {
        if (idx[j] < 0 || idx[j] >= size) {
            PyErr_Format(PyExc_ValueError, "'%s': a gathered element out of range", name);
            return -1;
        }
    }
    return 0;
}

/* seq: a list of (col, source array, index array); columns within the row's width */
static int gathers(plan_t *p, PyObject *plan, const char *name, gather_t **out,
                   Py_ssize_t *count) {
    PyObject *seq = entry(plan, name);
    if (seq == NULL) return -1;
    if (!PyList_Check(seq)) {
        PyErr_Format(PyExc_TypeError, "'%s' must be a list", name);
        return -1;
    }
    Py_ssize_t k = PyList_GET_SIZE(seq);
    *count = k;
    *out = (gather_t *)calloc(k ? (size_t)k : 1, sizeof(gather_t));
    if (*out == NULL) {
        PyErr_NoMemory();
        return -1;
    }
    for (Py_ssize_t i = 0; i < k; i++) {
        gather_t *g = &(*out)[i];
        PyObject *src, *idx;
        if (!PyArg_ParseTuple(PyList_GET_ITEM(seq, i), "nOO", &g->col, &src, &idx)) return -1;
        const Py_ssize_t any[1] = {-1};
        g->idx = (const intptr_t *)view_of(p, idx, name, 'i', 0, 1, any);
        if (g->idx == NULL) return -1;
        g->count = p->views[p->n_views - 1].shape[0];
        Py_buffer *sv = &p->views[p->n_views];
        if ((g->src = (const double *)view_of(p, src, name, 'd', 0, 1, any)) == NULL) return -1;
        if (in_data(p, sv, g->idx, g->count, name) < 0) return -1;
        if (g->col < 0 || g->col + g->count > p->width) {
            PyErr_Format(PyExc_ValueError, "'%s': columns beyond the row's width", name);
            return -1;
        }
    }
    return 0;
}

static int sampler(plan_t *p, PyObject *plan, Py_ssize_t n) {
    if (PyDict_GetItemString(plan, "rows") == NULL) return 0; /* no log */
    if ((p->rows = (double *)array(p, plan, "rows", 'd', 1, 2, -1, -1, 0)) == NULL) return -1;
    p->batch = p->views[p->n_views - 1].shape[0];
    p->width = p->views[p->n_views - 1].shape[1];
    if ((p->times = (double *)array(p, plan, "times", 'd', 1, 1, p->batch, 0, 0)) == NULL)
        return -1;
    p->ctrl_state = (const double *)array(p, plan, "controller_state", 'd', 0, 2, 5, n, 0);
    if (p->ctrl_state == NULL) return -1;
    long ctrl_col, length_col;
    if (integer(plan, "controller_column", &ctrl_col) < 0 ||
        integer(plan, "length_column", &length_col) < 0)
        return -1;
    p->ctrl_col = ctrl_col;
    p->length_col = length_col;
    if (ctrl_col < 0 || ctrl_col + 5 * n > p->width || length_col < 0 ||
        length_col + n > p->width) {
        PyErr_SetString(PyExc_ValueError, "the sampler's columns are beyond its width");
        return -1;
    }
    if (gathers(p, plan, "state_gathers", &p->state, &p->n_state) < 0 ||
        gathers(p, plan, "applied_gathers", &p->applied, &p->n_applied) < 0)
        return -1;
    return 0;
}

static int scene(plan_t *p, PyObject *plan) {
    p->scene_every = 1;
    if (PyDict_GetItemString(plan, "scene_times") == NULL) return 0; /* no /tf */
    if ((p->sc_t = (double *)array(p, plan, "scene_times", 'd', 1, 1, -1, 0, 0)) == NULL)
        return -1;
    const Py_ssize_t b = p->views[p->n_views - 1].shape[0], nb = p->m->nbody;
    p->scene_batch = b;
    if ((p->sc_xpos = (double *)array(p, plan, "scene_xpos", 'd', 1, 3, b, nb, 3)) == NULL ||
        (p->sc_xquat = (double *)array(p, plan, "scene_xquat", 'd', 1, 3, b, nb, 4)) == NULL ||
        (p->sc_xmat = (double *)array(p, plan, "scene_xmat", 'd', 1, 3, b, nb, 9)) == NULL)
        return -1;
    if (integer(plan, "scene_every", &p->scene_every) < 0) return -1;
    if (p->scene_every < 1) {
        PyErr_SetString(PyExc_ValueError, "'scene_every' must be >= 1");
        return -1;
    }
    return 0;
}

static void *address(PyObject *plan, const char *name) {
    PyObject *item = entry(plan, name);
    return item == NULL ? NULL : PyLong_AsVoidPtr(item);
}

/* prepare(plan: dict, controller: dict) -> capsule

   plan: the MuJoCo functions (mj_step1, mj_step2, mj_step, mju_setLogHandler: addresses
   in the loaded library), model and data (addresses of the mjModel and mjData), the
   muscles' tendon and actuator (int64 (n,)) and length (float64 (n,)), the loop's counts
   (substeps, log_every, check_every, n_control), the sampler's arrays (rows, times,
   controller_state, controller_column, length_column, state_gathers, applied_gathers;
   absent without a log) and the scene's (scene_every, scene_times, scene_xpos,
   scene_xquat, scene_xmat; absent without /tf). controller: NeuronController.arrays(). */
static PyObject *prepare(PyObject *self, PyObject *args) {
    PyObject *plan, *arrays;
    if (!PyArg_ParseTuple(args, "O!O!", &PyDict_Type, &plan, &PyDict_Type, &arrays)) return NULL;
    plan_t *p = (plan_t *)calloc(1, sizeof(plan_t));
    if (p == NULL) return PyErr_NoMemory();
    PyObject *capsule = PyCapsule_New(p, CAPSULE, plan_free);
    if (capsule == NULL) {
        free(p);
        return NULL;
    }
    p->step1 = (step_fn)address(plan, "mj_step1");
    p->step2 = (step_fn)address(plan, "mj_step2");
    p->step = (step_fn)address(plan, "mj_step");
    p->set_log_handler = (set_handler_fn)address(plan, "mju_setLogHandler");
    p->m = (const mjModel *)address(plan, "model");
    p->d = (mjData *)address(plan, "data");
    if (PyErr_Occurred()) goto fail;
    if (!p->step1 || !p->step2 || !p->step || !p->set_log_handler || !p->m || !p->d) {
        PyErr_SetString(PyExc_ValueError, "the step loop's plan has a null address");
        goto fail;
    }
    if ((p->tendon = (const intptr_t *)array(p, plan, "tendon", 'i', 0, 1, -1, 0, 0)) == NULL)
        goto fail;
    const Py_ssize_t n = p->views[p->n_views - 1].shape[0];
    if ((p->actuator = (const intptr_t *)array(p, plan, "actuator", 'i', 0, 1, n, 0, 0)) ==
            NULL ||
        (p->length = (double *)array(p, plan, "length", 'd', 1, 1, n, 0, 0)) == NULL)
        goto fail;
    for (Py_ssize_t i = 0; i < n; i++) {
        if (p->tendon[i] < 0 || p->tendon[i] >= p->m->ntendon || p->actuator[i] < 0 ||
            p->actuator[i] >= p->m->nu) {
            PyErr_SetString(PyExc_ValueError, "a muscle's tendon or actuator is out of range");
            goto fail;
        }
    }
    if (controller(p, arrays, n) < 0) goto fail;
    if (integer(plan, "substeps", &p->substeps) < 0 ||
        integer(plan, "log_every", &p->log_every) < 0 ||
        integer(plan, "check_every", &p->check_every) < 0 ||
        integer(plan, "n_control", &p->n_control) < 0)
        goto fail;
    if (p->log_every < 1 || p->check_every < 1 || p->substeps < 1) {
        PyErr_SetString(PyExc_ValueError, "substeps, log_every and check_every must be >= 1");
        goto fail;
    }
    if (sampler(p, plan, n) < 0 || scene(p, plan) < 0) goto fail;
    return capsule;
fail:
    Py_DECREF(capsule);
    return NULL;
}

/* MuJoCo's errors (mju_error) inside run() jump back to run() of the same thread; outside
   run() they go to the handler that was active before (the default one, which calls the
   mujoco package's legacy handler). The handler is installed once and stays. */
static _Thread_local jmp_buf error_jump;
static _Thread_local int in_run = 0;
static _Thread_local char error_text[2200]; /* func: subject */
static mjfLogHandler previous_handler = NULL;
static int handler_installed = 0;

static void on_mujoco_message(const mjLogMessage *msg) {
    if (in_run && msg->level == mjLOG_ERROR) {
        if (msg->func != NULL)
            snprintf(error_text, sizeof error_text, "%s: %s", msg->func, msg->subject);
        else
            snprintf(error_text, sizeof error_text, "%s", msg->subject);
        longjmp(error_jump, 1);
    }
    if (previous_handler != NULL) previous_handler(msg);
}

static void install_error_handler(set_handler_fn set_log_handler) {
    if (handler_installed) return;
    previous_handler = set_log_handler(on_mujoco_message);
    handler_installed = 1;
}

/* NeuronController.step (musclerun/neuron.py), operation by operation. */
static void neuron_step(controller_t *c, const double *length) {
    const Py_ssize_t n = c->n;
    double *x = c->x, *b = c->b, *y = c->y, *u = c->u, *tmp = c->tmp;
    for (Py_ssize_t i = 0; i < n; i++) {
        double s_rel = length[i] - c->s_min[i];
        s_rel *= c->inv_span[i];
        c->s_rel[i] = s_rel;
        /* x <- u + (x - u) exp(-dt/tau_x),  u = w_s s_rel + w_y y */
        u[i] = c->w_s[i] * s_rel;
        tmp[i] = c->w_y[i] * y[i];
        u[i] += tmp[i];
        x[i] -= u[i];
        x[i] *= c->decay[i];
        x[i] += u[i];
        /* b <- b + dt (y - y_b) / tau_b */
        tmp[i] = y[i] - c->y_b[i];
        tmp[i] *= c->db_gain[i];
        b[i] += tmp[i];
    }
    /* y = (1 + tanh(a (x - b) / 2)) / 2 */
    for (Py_ssize_t i = 0; i < n; i++) {
        tmp[i] = x[i] - b[i];
        tmp[i] *= c->half_a[i];
        tmp[i] = tanh(tmp[i]);
        tmp[i] += 1.0;
        y[i] = tmp[i] * 0.5;
    }
    /* s_t = s_min + sum_j mix_value[j] * y[mix_column[j]], in the order of j */
    for (Py_ssize_t i = 0; i < n; i++) {
        double acc = y[c->mix_column[i]] * c->mix_value[i];
        for (Py_ssize_t j = 1; j < c->k; j++)
            acc += y[c->mix_column[j * n + i]] * c->mix_value[j * n + i];
        c->target[i] = acc + c->s_min[i];
    }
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
    for (Py_ssize_t i = 0; i < p->c.n; i++)
        if (!isfinite(p->c.x[i]) || !isfinite(p->c.b[i])) return 1;
    return 0;
}

/* the number of multiples of `every` in k0 .. k1 - 1 (0 <= k0 <= k1) */
static long multiples(long k0, long k1, long every) {
    return (k1 + every - 1) / every - (k0 + every - 1) / every;
}

/* run(plan, k0, k1, rows_filled, scene_filled)
       -> (k_end, rows_filled, scene_filled, unstable, mujoco_error)

   Control periods k0 .. k1 - 1; stops after a check period that finds the state unstable
   (k_end is then that period + 1). The caller chooses k1 so that the sampler's and the
   scene's rows do not run out (checked: a ValueError otherwise). A MuJoCo error
   (mju_error) stops in period k_end, with its text as mujoco_error (else None); the rows
   filled are complete samples. */
static PyObject *run(PyObject *self, PyObject *args) {
    PyObject *capsule;
    long k0, k1;
    Py_ssize_t r, s;
    if (!PyArg_ParseTuple(args, "Ollnn", &capsule, &k0, &k1, &r, &s)) return NULL;
    plan_t *p = (plan_t *)PyCapsule_GetPointer(capsule, CAPSULE);
    if (p == NULL) return NULL;
    if (k0 < 0 || k1 < k0) {
        PyErr_SetString(PyExc_ValueError, "run: expected 0 <= k0 <= k1");
        return NULL;
    }
    if (p->rows != NULL && r + multiples(k0, k1, p->log_every) > p->batch) {
        PyErr_SetString(PyExc_ValueError, "run: the sampler's rows would run out");
        return NULL;
    }
    if (p->sc_t != NULL && s + multiples(k0, k1, p->scene_every) > p->scene_batch) {
        PyErr_SetString(PyExc_ValueError, "run: the scene's rows would run out");
        return NULL;
    }
    const mjModel *m = p->m;
    mjData *d = p->d;
    const int nb = m->nbody;
    const Py_ssize_t n = p->c.n;
    volatile long k = k0;
    volatile Py_ssize_t rows = r, scene = s;
    volatile int bad = 0;
    /* the whole segment runs without the GIL (another thread, such as the log's chunk
       writer, runs meanwhile) */
    PyThreadState *volatile released = NULL;
    install_error_handler(p->set_log_handler);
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
        for (Py_ssize_t i = 0; i < n; i++) p->length[i] = d->ten_length[p->tendon[i]];
        neuron_step(&p->c, p->length);
        for (Py_ssize_t i = 0; i < n; i++) d->ctrl[p->actuator[i]] = p->c.target[i];
        const int log_now = p->rows != NULL && k % p->log_every == 0;
        double *row = log_now ? p->rows + rows * p->width : NULL;
        if (log_now) {
            p->times[rows] = d->time;
            memcpy(row + p->ctrl_col, p->ctrl_state, sizeof(double) * 5 * n);
            memcpy(row + p->length_col, p->length, sizeof(double) * n);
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

/* c_tanh(x) -> the C library's tanh(x), which the neuron step calls (steploop.py checks
   once per process that it is Python's math.tanh) */
static PyObject *c_tanh(PyObject *self, PyObject *arg) {
    double x = PyFloat_AsDouble(arg);
    if (x == -1.0 && PyErr_Occurred()) return NULL;
    return PyFloat_FromDouble(tanh(x));
}

static PyMethodDef methods[] = {
    {"prepare", prepare, METH_VARARGS, "A plan of the step loop for run()."},
    {"run", run, METH_VARARGS, "Control periods k0 .. k1 - 1 of a plan."},
    {"c_tanh", c_tanh, METH_O, "The C library's tanh, as the neuron step calls it."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_steploop", "The step loop's control periods in C.", -1, methods,
};

#ifndef MUSCLERUN_SOURCE_SHA256 /* setup.py defines it: the SHA-256 of the sources */
#define MUSCLERUN_SOURCE_SHA256 ""
#endif

PyMODINIT_FUNC PyInit__steploop(void) {
    PyObject *mod = PyModule_Create(&module);
    if (mod == NULL) return NULL;
    PyObject *names = PyTuple_New(N_CONTROLLER);
    if (names == NULL) {
        Py_DECREF(mod);
        return NULL;
    }
    for (int i = 0; i < N_CONTROLLER; i++)
        PyTuple_SET_ITEM(names, i, PyUnicode_FromString(CONTROLLER_NAMES[i]));
    if (PyModule_AddIntConstant(mod, "MJVERSION_HEADER", mjVERSION_HEADER) < 0 ||
        PyModule_AddStringConstant(mod, "SOURCE_SHA256", MUSCLERUN_SOURCE_SHA256) < 0 ||
        PyModule_AddObject(mod, "CONTROLLER_ARRAYS", names) < 0) {
        Py_DECREF(names);
        Py_DECREF(mod);
        return NULL;
    }
    return mod;
}
