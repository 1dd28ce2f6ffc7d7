/* The master's ticks in C: a compiled plan of FMI calls, executed for many ticks at once.
 *
 * orchestration/master/cloop.py turns one run's operations (the set/get/doStep closures the call
 * paths build, each carrying a description of the FMI call it makes, see calls.PlanCall) into a
 * flat list of primitive calls: function pointer, instance, value references, where the values
 * come from and go to in the loop's value array `ext`, and the step multiple. Plan.run executes
 * ticks k .. k_end - 1 exactly as orchestration/master/execution.py's _span_multirate does:
 *
 *   t = t0 + k h
 *   phase A: the sets and gets due at k (k % m == 0), in dependency order
 *   every output got finite, else stop (NONFINITE)
 *   k % every == 0: the row (t, ext[rec_pos]) into `rows`
 *   phase B: the late sets and doSteps due at k, each step min(m, n - k) h
 *   delayed copies ext[prev_dst] = ext[prev_src]
 *
 * and returns to Python at the chunk's end, at a non-OK status or an Error-status log message
 * (the instance's error counter, which its log sink increments, _fmilog.c), a non-finite output, an
 * exception a GIL-holding library left set, an FMI 3 terminateSimulation, or an Int64 value beyond
 * 2^53. Python then builds the same SimulationError its own loop would.
 *
 * A set is skipped when the values gathered equal, byte for byte, the ones it set last (FMI 2.0
 * 3.2.3), as the Python closures do. The GIL is held around calls into PythonFMU libraries (they
 * take it for the whole call anyway) and released around every other call; a plan of native
 * FMUs only releases it once for the whole chunk. With `times` given, each primitive's wall time
 * (CLOCK_MONOTONIC) is added to times[i] (run --profile); without it nothing is timed.
 *
 * Before every primitive the plan writes which one it is and the tick's time into the run's status
 * record (orchestration/runstatus.py: two doubles, which a supervisor process reads when this one
 * dies or hangs inside an FMU). A chunk is bounded in wall time as well as in ticks: after a tick
 * that ends past `max_wall` seconds from the chunk's start (a coarse clock, a few ns per read) it
 * returns to Python at once, so Ctrl-C, --timeout and the progress bar answer within a fraction of a
 * second whatever an FMU's speed.
 *
 * Two kinds of primitive are no FMI call. A connection's transformation (K_LIN: factor * x +
 * offset; K_MAP: a table of source values to targets, an unlisted value passing unchanged)
 * writes the slot of ext its input is set from, as master/layout.py's closure does. An operation
 * without a plan of its own (a String connection, a model-exchange component) is called as its
 * Python closure, op(t) (K_PY) or op(t, dt) (K_PYSTEP), with the GIL held: a plan that has one
 * never releases the GIL for the whole chunk, and the exception the closure raises stops the
 * plan (R_RAISED) and is handed back to Python as it is.
 *
 * Compiled with -ffp-contract=off (setup.py): t0 + k h and factor * x + offset must round as
 * Python's do.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

enum { K_SET = 0, K_GET = 1, K_STEP = 2, K_LIN = 3, K_MAP = 4, K_PY = 5, K_PYSTEP = 6, K_COPY = 7, K_ITEMS = 8 };
enum { R_DONE = 0, R_STATUS = 1, R_NONFINITE = 2, R_RAISED = 3, R_TERMINATE = 4, R_WIDE = 5, R_ROWS = 6, R_ITEM = 7 };
/* machine types, as orchestration/fmi/calls.py's MTYPES numbers them */
enum { T_F64, T_F32, T_I8, T_U8, T_I16, T_U16, T_I32, T_U32, T_I64, T_U64, T_BOOL_BYTE };

typedef int (*vals2_fn)(void *, const unsigned int *, size_t, void *);
typedef int (*vals3_fn)(void *, const unsigned int *, size_t, void *, size_t);
typedef int (*step2_fn)(void *, double, double, int);
typedef int (*step3_fn)(void *, double, double, unsigned char, unsigned char *, unsigned char *, unsigned char *,
                        double *);

typedef struct {
    int kind, abi, mtype, hold_gil, wide, comp;
    int is_set;                    /* part of its component's set operation (an early end skips it) */
    long long m;
    void *fn, *c;
    const unsigned int *vrs;
    size_t n, nvr;                 /* values, value references (fewer where an FMI 3 array is one) */
    const Py_ssize_t *src0, *src1; /* set: positions in ext at tick 0 and later; K_LIN, K_MAP: the
                                      source's (NULL: not transformed at that tick) */
    const Py_ssize_t *dst;         /* get of a typed batch, K_LIN, K_MAP: positions in ext (else NULL) */
    double *buf;                   /* set: gathered values; get of Float64: where the FMU writes;
                                      K_LIN: factor, offset; K_MAP: the n source values listed */
    void *values;                  /* typed batch: the FMU's values (NULL for Float64); K_MAP: targets */
    double *last;                  /* set: values set last */
    int has_last;
    const long *errors;            /* the log sink's count of Error-status messages */
    PyObject *py0, *py1;           /* K_PY, K_PYSTEP: the closure of tick 0 and of later ticks */
} Op;

typedef struct {
    PyObject_HEAD
    Op *ops;
    Py_ssize_t n_ops, n_a;
    double *ext;
    Py_ssize_t n_out;
    long long n_ticks, every;
    double t0, h;
    const Py_ssize_t *rec_pos, *prev_src, *prev_dst;
    Py_ssize_t n_rec, n_prev;
    int release_all, reset_after_first;
    long long *progress;           /* [rows written in this chunk, tick being run] */
    double *status;                /* the run's status record (runstatus.py): [where, t] */
    double status_base;            /* where of primitive 0 in the record's names table */
    double wall_end;               /* the chunk ends after the tick that passes this (coarse clock, s) */
    double *times;                 /* per primitive seconds, or NULL */
    PyObject *keep;                /* the Python objects behind every address */
} Plan;

static void *addr(PyObject *seq, Py_ssize_t i)
{
    return PyLong_AsVoidPtr(PyTuple_GET_ITEM(seq, i));
}

static long long as_long(PyObject *seq, Py_ssize_t i)
{
    return PyLong_AsLongLong(PyTuple_GET_ITEM(seq, i));
}

typedef struct {
    int reason, status;
    Py_ssize_t op;
    long long k;
    size_t elem;
    int timed;                     /* the chunk ended early at its wall-time bound (k: the next tick) */
} Stop;

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* the clock of a chunk's wall-time bound: a few ns per read (the kernel's tick, ~4 ms resolution,
 * is fine for a bound of 100 ms) */
static double coarse_now(void)
{
    struct timespec ts;
#ifdef CLOCK_MONOTONIC_COARSE
    clock_gettime(CLOCK_MONOTONIC_COARSE, &ts);
#else
    clock_gettime(CLOCK_MONOTONIC, &ts);
#endif
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* the step of a primitive of step multiple m at tick k: min(m, n - k) h, as Python computes it */
static double step_size(const Plan *p, const Op *op, long long k)
{
    return (double)(op->m < p->n_ticks - k ? op->m : p->n_ticks - k) * p->h;
}

/* the primitives that are no FMI call: transformations and Python closures */
#include "_fmiplan_other.h"

/* A primitive is a tuple of 18 items; items 0, 11, 16 and 17 are always its kind, step multiple,
 * component index and whether it belongs to its component's set operation. The others:
 *   K_SET, K_GET, K_STEP: abi, mtype, fn, c, vrs, n, src0 | dst, src1, buf, values, -, hold_gil,
 *                         errors, wide, nvr (1 .. 10, 12 .. 15)
 *   K_LIN, K_MAP, K_COPY: dst (5), n (6), src0 (7), src1 (8), buf (9), values (10)
 *   K_ITEMS:              n (6), src0 (7), src1 (8), buf (9): the n values allowed
 *   K_PY, K_PYSTEP:       the closure of later ticks (3) and of tick 0 (4), Python callables */
static int parse_fmi(PyObject *t, Op *op)
{
    op->abi = (int)as_long(t, 1);
    op->mtype = (int)as_long(t, 2);
    op->fn = addr(t, 3);
    op->c = addr(t, 4);
    op->vrs = (const unsigned int *)addr(t, 5);
    op->n = (size_t)PyLong_AsSize_t(PyTuple_GET_ITEM(t, 6));
    if (op->kind == K_SET) {
        op->src0 = (const Py_ssize_t *)addr(t, 7);
        op->src1 = (const Py_ssize_t *)addr(t, 8);
    } else {
        op->dst = (const Py_ssize_t *)addr(t, 7);
    }
    op->buf = (double *)addr(t, 9);
    op->values = addr(t, 10);
    op->hold_gil = (int)as_long(t, 12);
    op->errors = (const long *)addr(t, 13);
    op->wide = (int)as_long(t, 14);
    op->nvr = (size_t)PyLong_AsSize_t(PyTuple_GET_ITEM(t, 15));
    if (PyErr_Occurred())
        return -1;
    if (op->fn == NULL || op->errors == NULL || (op->abi != 2 && op->abi != 3) || op->mtype < T_F64
        || op->mtype > T_BOOL_BYTE) {
        PyErr_SetString(PyExc_ValueError, "Plan: expected a function, an error counter, FMI 2 or 3 and a known type");
        return -1;
    }
    if (op->kind == K_SET && op->n > 0) {
        op->last = (double *)PyMem_Calloc(op->n, sizeof(double));
        if (op->last == NULL) {
            PyErr_NoMemory();
            return -1;
        }
    }
    return 0;
}

static int parse_op(PyObject *t, Op *op)
{
    if (!PyTuple_Check(t) || PyTuple_GET_SIZE(t) != 18) {
        PyErr_SetString(PyExc_TypeError, "Plan: expected each operation as a tuple of 18 items");
        return -1;
    }
    op->kind = (int)as_long(t, 0);
    op->m = as_long(t, 11);
    op->comp = (int)as_long(t, 16);
    op->is_set = (int)as_long(t, 17);
    if (PyErr_Occurred())
        return -1;
    if (op->m < 1 || op->kind < K_SET || op->kind > K_ITEMS) {
        PyErr_SetString(PyExc_ValueError, "Plan: expected a step multiple >= 1 and a kind 0-8");
        return -1;
    }
    if (op->kind == K_PY || op->kind == K_PYSTEP)
        return parse_python(t, op);
    if (op->kind == K_LIN || op->kind == K_MAP || op->kind == K_COPY || op->kind == K_ITEMS)
        return parse_transform(t, op);
    return parse_fmi(t, op);
}

/* double -> the FMU's type, as numpy's assignment casts (C casts) */
static void to_typed(int mtype, const double *b, void *v, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        switch (mtype) {
        case T_F64: ((double *)v)[i] = b[i]; break;
        case T_F32: ((float *)v)[i] = (float)b[i]; break;
        case T_I8: ((int8_t *)v)[i] = (int8_t)b[i]; break;
        case T_U8: ((uint8_t *)v)[i] = (uint8_t)b[i]; break;
        case T_I16: ((int16_t *)v)[i] = (int16_t)b[i]; break;
        case T_U16: ((uint16_t *)v)[i] = (uint16_t)b[i]; break;
        case T_I32: ((int32_t *)v)[i] = (int32_t)b[i]; break;
        case T_U32: ((uint32_t *)v)[i] = (uint32_t)b[i]; break;
        case T_I64: ((int64_t *)v)[i] = (int64_t)b[i]; break;
        case T_U64: ((uint64_t *)v)[i] = (uint64_t)b[i]; break;
        case T_BOOL_BYTE: ((unsigned char *)v)[i] = b[i] != 0; break;
        }
    }
}

static double from_typed(int mtype, const void *v, size_t i)
{
    switch (mtype) {
    case T_F64: return ((const double *)v)[i];
    case T_F32: return (double)((const float *)v)[i];
    case T_I8: return (double)((const int8_t *)v)[i];
    case T_U8: return (double)((const uint8_t *)v)[i];
    case T_I16: return (double)((const int16_t *)v)[i];
    case T_U16: return (double)((const uint16_t *)v)[i];
    case T_I32: return (double)((const int32_t *)v)[i];
    case T_U32: return (double)((const uint32_t *)v)[i];
    case T_I64: return (double)((const int64_t *)v)[i];
    case T_U64: return (double)((const uint64_t *)v)[i];
    case T_BOOL_BYTE: return ((const unsigned char *)v)[i] ? 1.0 : 0.0;
    }
    return 0.0; /* not reached: parse_op accepts the types above only */
}

/* the FMI call of one primitive; returns its status */
static int call(Plan *p, Op *op, double t, long long k, unsigned char *term)
{
    void *vals = op->values ? op->values : op->buf;
    int st;
    PyThreadState *save = NULL;
    if (!p->release_all && !op->hold_gil)
        save = PyEval_SaveThread();
    if (op->kind == K_STEP) {
        double dt = step_size(p, op, k);
        if (op->abi == 2) {
            st = ((step2_fn)op->fn)(op->c, t, dt, 1);
        } else {
            unsigned char event = 0, early = 0;
            double last_t = 0.0;
            st = ((step3_fn)op->fn)(op->c, t, dt, 1, &event, term, &early, &last_t);
        }
    } else if (op->abi == 2) {
        st = ((vals2_fn)op->fn)(op->c, op->vrs, op->n, vals);
    } else {
        st = ((vals3_fn)op->fn)(op->c, op->vrs, op->nvr, vals, op->n);
    }
    if (save != NULL)
        PyEval_RestoreThread(save);
    return st;
}

/* one primitive at tick k; 0 to go on, 1 with `stop` filled */
static int run_op(Plan *p, Py_ssize_t i, long long k, double t, Stop *stop)
{
    Op *op = &p->ops[i];
    unsigned char term = 0;
    double a = 0.0;
    p->status[0] = p->status_base + (double)i;   /* what a supervisor names if this call never returns */
    if (op->kind > K_STEP)
        return run_other(p, i, k, t, stop);
    if (op->kind == K_SET) {
        const Py_ssize_t *src = k == 0 ? op->src0 : op->src1;
        for (size_t j = 0; j < op->n; j++)
            op->buf[j] = p->ext[src[j]];
        if (op->has_last && memcmp(op->buf, op->last, op->n * sizeof(double)) == 0)
            return 0;
        memcpy(op->last, op->buf, op->n * sizeof(double));
        op->has_last = 1;
        if (op->values)
            to_typed(op->mtype, op->buf, op->values, op->n);
    }
    if (p->times)
        a = now();
    int st = call(p, op, t, k, &term);
    if (p->times)
        p->times[i] += now() - a;
    if (op->hold_gil && !p->release_all && PyErr_Occurred()) {
        stop->reason = R_RAISED;
    } else if (st > 1 || *op->errors) {
        stop->reason = R_STATUS;
    } else if (term) {
        stop->reason = R_TERMINATE;
    } else {
        if (op->kind == K_GET && op->values) {
            for (size_t j = 0; j < op->n; j++)
                p->ext[op->dst[j]] = from_typed(op->mtype, op->values, j);
            if (op->wide) {
                for (size_t j = 0; j < op->n; j++) {
                    if (fabs(p->ext[op->dst[j]]) > 9007199254740992.0) {
                        stop->reason = R_WIDE;
                        stop->elem = j;
                        goto stopped;
                    }
                }
            }
        }
        return 0;
    }
stopped:
    stop->status = st;
    stop->op = i;
    stop->k = k;
    return 1;
}

/* after tick 0 the Python loop's later operations are separate closures, each remembering its own
 * last values */
static void after_tick(Plan *p, long long k)
{
    for (Py_ssize_t j = 0; j < p->n_prev; j++)
        p->ext[p->prev_dst[j]] = p->ext[p->prev_src[j]];
    if (k == 0 && p->reset_after_first)
        for (Py_ssize_t i = 0; i < p->n_ops; i++)
            p->ops[i].has_last = 0;
}

/* an operation of step multiple m runs at the ticks k % m == 0 (no division for m = 1) */
#define DUE(op, k) ((op).m == 1 || (k) % (op).m == 0)

/* after phase A of tick k: 1 with `stop` filled if an output is not finite (the Python loop's check) */
static int nonfinite(Plan *p, long long k, Stop *stop)
{
    for (Py_ssize_t j = 0; j < p->n_out; j++) {
        if (!isfinite(p->ext[j])) {
            stop->reason = R_NONFINITE;
            stop->k = k;
            return 1;
        }
    }
    return 0;
}

/* ticks k .. k_end - 1 (or, with `last`, phase A of tick k alone); 0, or 1 with `stop` filled */
static int ticks(Plan *p, long long k, long long k_end, int last, double *rows, Py_ssize_t max_rows, Stop *stop)
{
    Py_ssize_t w = 1 + p->n_rec;
    /* the next recorded tick: a countdown instead of a 64-bit division per tick */
    long long next_rec = (k + p->every - 1) / p->every * p->every;
    for (; k < k_end; k++) {
        double t = p->t0 + (double)k * p->h;
        p->progress[1] = k;
        p->status[1] = t;
        for (Py_ssize_t i = 0; i < p->n_a; i++)
            if (DUE(p->ops[i], k) && run_op(p, i, k, t, stop))
                return 1;
        if (nonfinite(p, k, stop))
            return 1;
        if (last)
            return 0;
        if (k == next_rec) {
            next_rec += p->every;
            if (p->progress[0] >= max_rows) {   /* the caller sizes rows for the chunk: a bug */
                stop->reason = R_ROWS;
                stop->k = k;
                return 1;
            }
            double *row = rows + w * p->progress[0];
            row[0] = t;
            for (Py_ssize_t j = 0; j < p->n_rec; j++)
                row[1 + j] = p->ext[p->rec_pos[j]];
            p->progress[0]++;
        }
        for (Py_ssize_t i = p->n_a; i < p->n_ops; i++)
            if (DUE(p->ops[i], k) && run_op(p, i, k, t, stop))
                return 1;
        after_tick(p, k);
        if (k + 1 < k_end && coarse_now() >= p->wall_end) {   /* an FMU turned slow: back to Python now */
            stop->timed = 1;
            stop->k = k + 1;
            return 0;
        }
    }
    return 0;
}

/* an early end (execution.py's _end_early): phase B of tick k after primitive `from`, the delayed
 * copies, then phase A of tick k + 1 without the sets of component `comp`, and its check */
static int early_end(Plan *p, long long k, Py_ssize_t from, int comp, Stop *stop)
{
    double t = p->t0 + (double)k * p->h;
    for (Py_ssize_t i = from + 1; i < p->n_ops; i++)
        if (DUE(p->ops[i], k) && run_op(p, i, k, t, stop))
            return 1;
    after_tick(p, k);
    k++;
    t = p->t0 + (double)k * p->h;
    p->progress[1] = k;
    p->status[1] = t;
    for (Py_ssize_t i = 0; i < p->n_a; i++)
        if (DUE(p->ops[i], k) && !(p->ops[i].comp == comp && p->ops[i].is_set) && run_op(p, i, k, t, stop))
            return 1;
    return nonfinite(p, k, stop);
}

static PyObject *result(Stop *stop, int stopped, long long k_end)
{
    PyObject *exc = Py_None;
    Py_INCREF(exc);
    if (stopped && stop->reason == R_RAISED) {
        PyObject *type, *value, *tb;
        PyErr_Fetch(&type, &value, &tb);
        PyErr_NormalizeException(&type, &value, &tb);
        if (value != NULL && tb != NULL)
            PyException_SetTraceback(value, tb);    /* a Python closure's traceback, for its re-raise */
        Py_XDECREF(type);
        Py_XDECREF(tb);
        if (value != NULL) {
            Py_DECREF(exc);
            exc = value;
        }
    }
    if (!stopped && !stop->timed)
        stop->k = k_end;
    return Py_BuildValue("(iLninN)", stop->reason, stop->k, stop->op, stop->status, (Py_ssize_t)stop->elem, exc);
}

/* Plan.finish(k, op, comp) -> (reason, tick, op, status, elem, exception or None) */
static PyObject *plan_finish(Plan *p, PyObject *args)
{
    long long k;
    Py_ssize_t from;
    int comp, stopped;
    Stop stop = {R_DONE, 0, -1, 0, 0, 0};
    if (!PyArg_ParseTuple(args, "Lni", &k, &from, &comp))
        return NULL;
    if (k < 0 || from < p->n_a || from >= p->n_ops) {
        PyErr_Format(PyExc_ValueError, "Plan.finish: expected k >= 0 and a phase-B primitive, got %lld, %zd", k, from);
        return NULL;
    }
    if (p->release_all) {
        Py_BEGIN_ALLOW_THREADS
        stopped = early_end(p, k, from, comp, &stop);
        Py_END_ALLOW_THREADS
    } else {
        stopped = early_end(p, k, from, comp, &stop);
    }
    return result(&stop, stopped, k + 1);
}

/* Plan.run(k, k_end, rows, last, max_wall) -> (reason, tick, op, status, elem, exception or None);
 * the chunk ends early, at a tick boundary, once it has run for max_wall seconds (tick: the next) */
static PyObject *plan_run(Plan *p, PyObject *args)
{
    long long k, k_end;
    int last;
    double max_wall;
    Py_buffer rows;
    Stop stop = {R_DONE, 0, -1, 0, 0, 0};
    if (!PyArg_ParseTuple(args, "LLw*pd", &k, &k_end, &rows, &last, &max_wall))
        return NULL;
    if (k < 0 || k_end < k || (last && k_end != k + 1)) {
        PyBuffer_Release(&rows);
        PyErr_Format(PyExc_ValueError, "Plan.run: expected 0 <= k <= k_end (k_end = k + 1 for the last tick), got %lld, %lld",
                     k, k_end);
        return NULL;
    }
    Py_ssize_t max_rows = rows.len / (Py_ssize_t)(sizeof(double) * (1 + p->n_rec));
    p->progress[0] = 0;
    p->wall_end = coarse_now() + max_wall;
    int stopped;
    if (p->release_all) {
        Py_BEGIN_ALLOW_THREADS
        stopped = ticks(p, k, k_end, last, (double *)rows.buf, max_rows, &stop);
        Py_END_ALLOW_THREADS
    } else {
        stopped = ticks(p, k, k_end, last, (double *)rows.buf, max_rows, &stop);
    }
    PyBuffer_Release(&rows);
    return result(&stop, stopped, k_end);
}

/* Plan.run_items(items, n_items, first, status, cur, start, t, dt) -> None, or (item, reason, op,
 * status, elem, exception): an isolated component's helper process (master/isolated_helper.py) runs
 * the calls its master queued. `items` (int32) holds kind << 16 | slot, the primitives of slot s are
 * first[s] .. first[s + 1] - 1 (int32); each item's status goes to status[i] (int32), the item
 * running to cur[0]. Every primitive runs with step multiple 1 at a tick k > 0 and step size dt; a
 * set is always made (its master skipped the unchanged ones already). */
static PyObject *plan_run_items(Plan *p, PyObject *args)
{
    unsigned long long items_a, first_a, status_a, cur_a;
    Py_ssize_t n_items, start;
    double t, dt;
    Stop stop = {R_DONE, 0, -1, 0, 0};
    if (!PyArg_ParseTuple(args, "KnKKKndd", &items_a, &n_items, &first_a, &status_a, &cur_a, &start, &t, &dt))
        return NULL;
    const int32_t *items = (const int32_t *)(uintptr_t)items_a, *first = (const int32_t *)(uintptr_t)first_a;
    int32_t *status = (int32_t *)(uintptr_t)status_a, *cur = (int32_t *)(uintptr_t)cur_a;
    p->h = dt;
    p->n_ticks = LLONG_MAX;
    Py_ssize_t i = start, failed = -1;
    PyThreadState *save = p->release_all ? PyEval_SaveThread() : NULL;
    for (; i < n_items && failed < 0; i++) {
        int slot = items[i] & 0xFFFF;
        *cur = (int32_t)i;
        for (Py_ssize_t j = first[slot]; j < first[slot + 1]; j++) {
            if (j < 0 || j >= p->n_ops) {
                stop.reason = R_ROWS;
                stop.op = j;
                failed = i;
                break;
            }
            p->ops[j].m = 1;
            p->ops[j].has_last = 0;
            if (run_op(p, j, 1, t, &stop)) {
                failed = i;
                break;
            }
        }
        status[i] = failed < 0 ? 0 : (stop.status > 1 ? stop.status : 3);
    }
    *cur = -1;
    if (save != NULL)
        PyEval_RestoreThread(save);
    if (failed < 0)
        Py_RETURN_NONE;
    PyObject *r = result(&stop, 1, 0);
    if (r == NULL)
        return NULL;
    PyObject *out = Py_BuildValue("(nO)", failed, r);
    Py_DECREF(r);
    return out;
}

static void plan_dealloc(Plan *p)
{
    if (p->ops) {
        for (Py_ssize_t i = 0; i < p->n_ops; i++) {
            PyMem_Free(p->ops[i].last);
            Py_XDECREF(p->ops[i].py0);
            Py_XDECREF(p->ops[i].py1);
        }
        PyMem_Free(p->ops);
    }
    Py_XDECREF(p->keep);
    Py_TYPE(p)->tp_free((PyObject *)p);
}

/* Plan(ops, n_a, ext, n_out, n_ticks, t0, h, every, rec_pos, prev_src, prev_dst, n_prev,
 *      release_all, reset_after_first, progress, times, keep, status, status_base); every array is an
 *      address */
static PyObject *plan_new(PyTypeObject *type, PyObject *args, PyObject *kw)
{
    PyObject *ops, *keep;
    Py_ssize_t n_a, n_out, n_rec, n_prev;
    long long n_ticks, every;
    double t0, h;
    PyObject *ext_a, *rec_a, *ps_a, *pd_a, *prog_a, *times_a, *status_a;
    double status_base;
    int release_all, reset_after_first;
    if (kw != NULL && PyDict_Size(kw) > 0) {
        PyErr_SetString(PyExc_TypeError, "Plan takes positional arguments only");
        return NULL;
    }
    if (!PyArg_ParseTuple(args, "O!nOnLddLOnOOnppOOOOd", &PyTuple_Type, &ops, &n_a, &ext_a, &n_out, &n_ticks, &t0,
                          &h, &every, &rec_a, &n_rec, &ps_a, &pd_a, &n_prev, &release_all, &reset_after_first, &prog_a,
                          &times_a, &keep, &status_a, &status_base))
        return NULL;
    if (every < 1 || n_a < 0 || n_a > PyTuple_GET_SIZE(ops)) {
        PyErr_SetString(PyExc_ValueError, "Plan: expected every >= 1 and 0 <= n_a <= len(ops)");
        return NULL;
    }
    Plan *p = (Plan *)type->tp_alloc(type, 0);
    if (p == NULL)
        return NULL;
    p->n_ops = PyTuple_GET_SIZE(ops);
    p->ops = (Op *)PyMem_Calloc(p->n_ops ? p->n_ops : 1, sizeof(Op));
    if (p->ops == NULL) {
        Py_DECREF(p);
        return PyErr_NoMemory();
    }
    p->keep = keep;
    Py_INCREF(keep);
    for (Py_ssize_t i = 0; i < p->n_ops; i++) {
        if (parse_op(PyTuple_GET_ITEM(ops, i), &p->ops[i]) < 0) {
            Py_DECREF(p);
            return NULL;
        }
    }
    for (Py_ssize_t i = 0; release_all && i < p->n_ops; i++) {
        if (p->ops[i].hold_gil) {
            /* a Python closure or a PythonFMU call needs the GIL: never released for the whole chunk */
            PyErr_SetString(PyExc_ValueError, "Plan: expected release_all false for a plan with a GIL-holding operation");
            Py_DECREF(p);
            return NULL;
        }
    }
    p->n_a = n_a;
    p->ext = (double *)PyLong_AsVoidPtr(ext_a);
    p->n_out = n_out;
    p->n_ticks = n_ticks;
    p->t0 = t0;
    p->h = h;
    p->every = every;
    p->rec_pos = (const Py_ssize_t *)PyLong_AsVoidPtr(rec_a);
    p->n_rec = n_rec;
    p->prev_src = (const Py_ssize_t *)PyLong_AsVoidPtr(ps_a);
    p->prev_dst = (const Py_ssize_t *)PyLong_AsVoidPtr(pd_a);
    p->n_prev = n_prev;
    p->release_all = release_all;
    p->reset_after_first = reset_after_first;
    p->progress = (long long *)PyLong_AsVoidPtr(prog_a);
    p->times = times_a == Py_None ? NULL : (double *)PyLong_AsVoidPtr(times_a);
    p->status = (double *)PyLong_AsVoidPtr(status_a);
    p->status_base = status_base;
    if (PyErr_Occurred() || p->ext == NULL || p->progress == NULL || p->status == NULL) {
        if (!PyErr_Occurred())
            PyErr_SetString(PyExc_ValueError, "Plan: expected the addresses of ext, progress and status, got null");
        Py_DECREF(p);
        return NULL;
    }
    return (PyObject *)p;
}

static PyMethodDef plan_methods[] = {
    {"run", (PyCFunction)plan_run, METH_VARARGS,
     "run(k, k_end, rows, last, max_wall) -> (reason, tick, op, status, elem, exception): ticks k .. k_end - 1, "
     "or fewer once max_wall seconds have passed (tick: the next to run)."},
    {"run_items", (PyCFunction)plan_run_items, METH_VARARGS,
     "run_items(items, n, first, status, cur, start, t, dt) -> None or (item, (reason, tick, op, status, elem, exc))."},
    {"finish", (PyCFunction)plan_finish, METH_VARARGS,
     "finish(k, op, comp) -> (reason, tick, op, status, elem, exception): an FMU's early end at tick k."},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject PlanType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "orchestration.fmi._fmiplan.Plan",
    .tp_basicsize = sizeof(Plan),
    .tp_dealloc = (destructor)plan_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "A compiled plan of one run's FMI calls (see orchestration/master/cloop.py).",
    .tp_methods = plan_methods,
    .tp_new = plan_new,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_fmiplan", "The master's ticks in C (optional; orchestration/master/cloop.py).",
    -1, NULL, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__fmiplan(void)
{
    if (PyType_Ready(&PlanType) < 0)
        return NULL;
    PyObject *m = PyModule_Create(&module);
    if (m == NULL)
        return NULL;
    Py_INCREF(&PlanType);
    if (PyModule_AddObject(m, "Plan", (PyObject *)&PlanType) < 0) {
        Py_DECREF(&PlanType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
