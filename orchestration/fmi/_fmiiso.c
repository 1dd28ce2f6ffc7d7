/* Out-of-process components: the master's side and the helper's side of one shared-memory channel.
 *
 * orchestration/master/isolated.py runs a component's FMU in a helper process (scenario key
 * `isolation = "process"`, `run --isolate`). The two processes share one memory file (memfd): a
 * header (Chan, below), then the values of every set and get of the component (doubles). The
 * master's operations on the component are three C functions with the FMI 2.0 signatures of
 * fmi2SetReal, fmi2GetReal and fmi2DoStep, so the C tick loop (_fmiplan.c) calls them as it calls
 * any native FMU, through a plain function pointer, with the GIL released:
 *
 *   iso_set   copies the values into the shared memory and queues "set slot s": no round trip;
 *   iso_step  queues "doStep(t, dt)" and the gets that come next in the tick order with no set
 *             before them (a component whose outputs are state only), wakes the helper and
 *             waits: ONE round trip, in which the helper runs every queued call;
 *   iso_get   returns the values that step prefetched, or queues "get slot g" and makes the
 *             round trip (a feedthrough component, whose get follows a set in the same tick).
 *             The last get of a feedthrough component that has no late inputs (nothing is set
 *             between that get and its step) also queues the tick's step after it: the helper
 *             answers after the get (part_seq) and steps on, so the step is posted as iso_step
 *             posts one ("set, get | doStep": ONE round trip per tick); iso_step then waits for
 *             it where the tick order has it (its (t, dt) checked against the ones it ran with).
 *
 * The helper (isolated_helper.py) answers tick commands in `serve_ticks`, in C: it waits, runs the
 * queued calls through the C plan of the component's ordinary in-process operations
 * (_fmiplan.Plan.run_items, which writes each call's status) and answers; a control command or a
 * failed call returns to Python.
 *
 * Waking: each side first spins on the other's sequence number for a few microseconds (the two
 * processes on two cores answer each other in well under a microsecond that way), then sleeps on
 * it with a futex (FUTEX_WAIT on the shared page); a side wakes the other with FUTEX_WAKE only if
 * that one said it sleeps. While it sleeps, the master looks every 10 ms whether the helper still
 * lives (poll on its pidfd), whether the run's wall-clock budget is over, and whether a signal
 * handler raised (a second Ctrl-C): each ends the round trip with ISO_DEAD, ISO_TIMEOUT or
 * ISO_INTERRUPTED, and the item the helper was running is left in the header for the message.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <errno.h>
#include <linux/futex.h>
#include <math.h>
#include <poll.h>
#include <sched.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#define MAX_ITEMS 256
enum { IT_SET = 1, IT_GET = 2, IT_STEP = 3 };
enum { CMD_TICK = 1, CMD_CONTROL = 2 };
/* a round trip that did not end with the helper's answer (FMI statuses are 0 .. 5) */
enum { ISO_DEAD = 16, ISO_TIMEOUT = 17, ISO_INTERRUPTED = 18, ISO_QUEUE = 19, ISO_AHEAD = 21 };

typedef struct {
    uint32_t cmd_seq;              /* futex word: the master's commands */
    uint32_t done_seq;             /* futex word: the helper's answers */
    uint32_t helper_sleeps, master_sleeps;
    int32_t cmd, n_items;
    int32_t cur_item;              /* the item the helper runs (-1: none) */
    int32_t fail_item;             /* the first item that failed (-1: none) */
    double t, dt;                  /* the step's communication point and size */
    int32_t items[MAX_ITEMS];      /* kind << 16 | slot */
    int32_t status[MAX_ITEMS];     /* per item: its status, -1 not run */
    uint32_t part_seq;             /* futex word: the helper ran the items before `split` */
    int32_t split;                 /* 0, or: answer (part_seq) after the first `split` items, then run the rest */
} Chan;

struct Group;
struct IsoOp;

/* the master's own state of one channel (process memory) */
typedef struct {
    Chan *ch;
    double *data;
    int64_t pidfd;
    double deadline;               /* CLOCK_MONOTONIC s; 0: none */
    double spin;                   /* s of spinning before sleeping */
    int64_t failure;               /* ISO_* of the last round trip, 0 */
    int64_t failed_item;           /* the item running when it failed */
    int64_t round_trips;           /* tick commands answered (tests, the bench) */
    struct Group *group;           /* the run's isolated components, NULL: every step waits */
    int32_t index;                 /* this component's place in the group (phase-B order) */
    int32_t pending;               /* a step was posted and not waited for */
    struct IsoOp *pending_op;      /* that step */
    int64_t step_item;             /* the item of the last step posted */
    double *tcell;                 /* the run's status record's time cell: the tick being run */
    double t0, h;                  /* the run's grid: t = t0 + k*h */
    int64_t n_ticks, multiple;     /* ticks of the run (no step at the last), this component's step multiple */
    int32_t eager_off;             /* no more steps run ahead (the run ends early) */
    int32_t split;                 /* the next command's split (Chan.split) */
} Master;

/* one operation of the master (process memory, built by isolated.py as a ctypes Structure) */
typedef struct IsoOp {
    Master *m;
    int32_t kind, slot, off, n;
    int32_t ready, status, item;   /* get: prefetched, its status, its index in the last command */
    int32_t n_pre;
    struct IsoOp **pre;            /* step: the gets prefetched after it */
    struct IsoOp *eager;           /* get: the component's step, run right after it in the same exchange */
    double et, edt;                /* step: the (t, dt) it ran ahead with */
} IsoOp;

/* The isolated components of one run in phase-B order, with their step multiples. A step is
 * posted without waiting; the last one due in a tick waits for every one posted, in that order,
 * so the helpers step in parallel and the first failure in phase-B order is the one reported. */
typedef struct Group {
    int32_t n, failed;             /* members; the first that failed in the last wait (-1: none) */
    int32_t failed_status, pad;
    double t0, h;
    Master **members;
    int64_t *multiple;
} Group;

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void futex_wait(uint32_t *addr, uint32_t val, double seconds)
{
    struct timespec ts = {(time_t)seconds, (long)((seconds - (double)(time_t)seconds) * 1e9)};
    syscall(SYS_futex, addr, FUTEX_WAIT, val, &ts, NULL, 0);
}

static void futex_wake(uint32_t *addr)
{
    syscall(SYS_futex, addr, FUTEX_WAKE, 1, NULL, NULL, 0);
}

/* A spinning side yields its core on every turn: where the other process waits for this core
 * (more runnable processes than cores), it runs at once; where the core is free, sched_yield
 * returns at once and the spin goes on. A bare busy loop was 20 times slower under load
 * (docs/master.md, "Isolation"). */
static inline void relax(void)
{
    sched_yield();
}

#define LOAD(x) __atomic_load_n(&(x), __ATOMIC_SEQ_CST)
#define STORE(x, v) __atomic_store_n(&(x), (v), __ATOMIC_SEQ_CST)

/* wait until *word != old: spin for `spin` s, then sleep in slices of `slice` s; between slices
 * `check(arg)` may end the wait (its nonzero result is returned) */
static int wait_change(uint32_t *word, uint32_t old, uint32_t *sleeps, double spin, double slice,
                       int (*check)(void *), void *arg)
{
    if (LOAD(*word) != old)
        return 0;
    if (spin > 0) {
        double end = now() + spin;
        for (unsigned i = 1;; i++) {
            if (LOAD(*word) != old)
                return 0;
            relax();
            if ((i & 7) == 0 && now() > end)
                break;
        }
    }
    for (;;) {
        STORE(*sleeps, 1);
        if (LOAD(*word) != old) {
            STORE(*sleeps, 0);
            return 0;
        }
        futex_wait(word, old, slice);
        STORE(*sleeps, 0);
        if (LOAD(*word) != old)
            return 0;
        int r = check(arg);
        if (r)
            return r;
    }
}

static int master_check(void *arg)
{
    Master *m = (Master *)arg;
    struct pollfd p = {(int)m->pidfd, POLLIN, 0};
    if (m->pidfd >= 0 && poll(&p, 1, 0) > 0)
        return ISO_DEAD;
    if (m->deadline > 0 && now() > m->deadline)
        return ISO_TIMEOUT;
    if (Py_IsInitialized()) {
        PyGILState_STATE g = PyGILState_Ensure();
        int r = PyErr_CheckSignals();
        if (r < 0)
            PyErr_Clear();     /* the adapter raises KeyboardInterrupt itself (isolated.py) */
        PyGILState_Release(g);
        if (r < 0)
            return ISO_INTERRUPTED;
    }
    return 0;
}

/* post the queued command (the helper starts on it) */
static int post(Master *m, int cmd)
{
    Chan *ch = m->ch;
    if (m->failure)
        return (int)m->failure;    /* a helper that died is not asked again */
    ch->cmd = cmd;
    ch->split = m->split;
    m->split = 0;
    ch->fail_item = -1;
    ch->cur_item = -1;
    uint32_t seq = ch->cmd_seq + 1;
    if (cmd == CMD_TICK)
        m->round_trips++;
    STORE(ch->cmd_seq, seq);
    if (LOAD(ch->helper_sleeps))
        futex_wake(&ch->cmd_seq);
    return 0;
}

/* wait for the helper's answer to the command posted: 0, or an ISO_* failure */
static int await(Master *m)
{
    Chan *ch = m->ch;
    uint32_t seq = ch->cmd_seq;
    int r = wait_change(&ch->done_seq, seq - 1, &ch->master_sleeps, m->spin, 0.01, master_check, m);
    if (r) {
        m->failure = r;
        m->failed_item = LOAD(ch->cur_item);
    }
    ch->n_items = 0;
    return r;
}

static int roundtrip(Master *m, int cmd)
{
    int r = post(m, cmd);
    return r ? r : await(m);
}

/* the answer to a posted step: its prefetched gets, and its status (or an ISO_* failure) */
static int step_answer(Master *m, IsoOp *op, int r)
{
    if (r)
        return r;
    for (int32_t j = 0; j < op->n_pre; j++) {
        int st = m->ch->status[op->pre[j]->item];
        if (st >= 0) {             /* a get that did not run (the step failed) is asked again */
            op->pre[j]->ready = 1;
            op->pre[j]->status = st;
        }
    }
    return m->ch->status[op->item];
}

/* wait for a step posted earlier, before anything else is queued for this helper */
static int settle_one(Master *m)
{
    if (!m->pending)
        return 0;
    m->pending = 0;
    return step_answer(m, m->pending_op, m->failure ? (int)m->failure : await(m));
}

/* every posted step of the group, in phase-B order: 0, or ISO_GROUP with the first failure kept */
enum { ISO_GROUP = 20 };
static int settle_group(Group *g)
{
    for (int32_t i = 0; i < g->n; i++) {
        int st = settle_one(g->members[i]);
        if (st > 1 && g->failed < 0) {
            g->failed = i;
            g->failed_status = st;
        }
    }
    return g->failed >= 0 ? ISO_GROUP : 0;
}

/* no member after `index` steps at tick k: the step of `index` is the tick's last one */
static int last_due(Group *g, int32_t index, double t)
{
    long long k = llround((t - g->t0) / g->h);
    for (int32_t j = index + 1; j < g->n; j++)
        if (g->multiple[j] == 1 || k % g->multiple[j] == 0)
            return 0;
    return 1;
}

static int queue(Master *m, int kind, int slot)
{
    Chan *ch = m->ch;
    if (ch->n_items >= MAX_ITEMS)
        return -1;
    ch->items[ch->n_items] = (kind << 16) | slot;
    ch->status[ch->n_items] = -1;
    return ch->n_items++;
}

/* the FMI 2.0 signatures: (instance, value references, count, values) and (instance, t, dt, newStep) */
int iso_set(void *c, const unsigned int *vrs, size_t n, double *values)
{
    IsoOp *op = (IsoOp *)c;
    (void)vrs;
    if (op->m->pending) {
        int st = settle_one(op->m);
        if (st > 1)
            return st;
    }
    if (op->m->failure)
        return (int)op->m->failure;
    memcpy(op->m->data + op->off, values, n * sizeof(double));
    return queue(op->m, IT_SET, op->slot) < 0 ? ISO_QUEUE : 0;
}

/* the step to run right after this get, in its exchange: the tick's (t, dt) when it is due */
static IsoOp *ahead(Master *m, IsoOp *op, double *t, double *dt)
{
    IsoOp *st = op->eager;
    if (st == NULL || m->eager_off || m->tcell == NULL || m->h <= 0)
        return NULL;
    *t = *m->tcell;
    long long k = llround((*t - m->t0) / m->h);
    if (k >= m->n_ticks || k % m->multiple != 0)
        return NULL;               /* the last tick's phase A: nothing steps beyond the stop */
    long long left = m->n_ticks - k;
    *dt = (double)(m->multiple < left ? m->multiple : left) * m->h;
    return st;
}

int iso_get(void *c, const unsigned int *vrs, size_t n, double *values)
{
    IsoOp *op = (IsoOp *)c;
    Master *m = op->m;
    (void)vrs;
    if (m->pending) {
        int st = settle_one(m);
        if (st > 1)
            return st;
    }
    if (op->ready) {
        op->ready = 0;
    } else {
        op->item = queue(m, IT_GET, op->slot);
        if (op->item < 0)
            return ISO_QUEUE;
        double t = 0, dt = 0;
        IsoOp *st = ahead(m, op, &t, &dt);
        if (st == NULL) {
            int r = roundtrip(m, CMD_TICK);
            if (r)
                return r;
            op->status = m->ch->status[op->item];
        } else {
            /* "sets, get | doStep": the helper answers after the get and steps on; the step is
             * then posted, as iso_step posts one, and waited for where the tick order has it
             * (so the tick's row is taken before a step that dies or hangs, as in-process) */
            m->ch->t = t;
            m->ch->dt = dt;
            st->item = queue(m, IT_STEP, st->slot);
            if (st->item < 0)
                return ISO_QUEUE;
            st->et = t;
            st->edt = dt;
            m->split = st->item;
            Chan *ch = m->ch;
            /* the helper writes part_seq only when it answers a split command: the word holds the
             * number of the last such one (0 before any), not the previous command's. Set to the
             * previous command's number now (nothing is posted and unanswered: the step posted
             * before was settled above), the wait below waits for this command's answer, instead
             * of returning at once after a command without a split (the first run-ahead tick
             * after initialisation, which read its get's values before the helper wrote them) */
            STORE(ch->part_seq, LOAD(ch->cmd_seq));
            int r = post(m, CMD_TICK);
            if (r)
                return r;
            uint32_t seq = ch->cmd_seq;
            r = wait_change(&ch->part_seq, seq - 1, &ch->master_sleeps, m->spin, 0.01, master_check, m);
            if (r) {
                m->failure = r;
                m->failed_item = LOAD(ch->cur_item);
                ch->n_items = 0;
                return r;
            }
            op->status = ch->status[op->item];
            if (op->status > 1) {  /* the step is not run: the answer follows at once */
                r = await(m);
                if (r)
                    return r;
            } else {
                m->pending = 1;
                m->pending_op = st;
                m->step_item = st->item;
            }
        }
    }
    if (op->status == 0)
        memcpy(values, m->data + op->off, n * sizeof(double));
    return op->status;
}

int iso_step(void *c, double t, double dt, int new_step)
{
    IsoOp *op = (IsoOp *)c;
    Master *m = op->m;
    (void)new_step;
    if (m->pending && m->pending_op == op && op->et == t && op->edt == dt && t == m->ch->t) {
        /* posted by its get (run ahead): waited for here, or with the group */
        op->et = op->edt = NAN;
        if (m->group == NULL)
            return settle_one(m);
        if (!last_due(m->group, m->index, t))
            return 0;
        return settle_group(m->group);
    }
    if (m->pending && m->pending_op == op)
        return ISO_AHEAD;          /* run ahead with another time or step size: a bug */
    if (m->pending) {
        int st = settle_one(m);
        if (st > 1)
            return st;
    }
    m->ch->t = t;
    m->ch->dt = dt;
    op->item = queue(m, IT_STEP, op->slot);
    if (op->item < 0)
        return ISO_QUEUE;
    m->step_item = op->item;
    for (int32_t j = 0; j < op->n_pre; j++) {
        op->pre[j]->ready = 0;
        op->pre[j]->item = queue(m, IT_GET, op->pre[j]->slot);
        if (op->pre[j]->item < 0)
            return ISO_QUEUE;
    }
    if (m->group == NULL)
        return step_answer(m, op, roundtrip(m, CMD_TICK));
    int r = post(m, CMD_TICK);
    if (r)
        return r;
    m->pending = 1;
    m->pending_op = op;
    if (!last_due(m->group, m->index, t))
        return 0;
    return settle_group(m->group);
}

/* ---- Python: the same calls for the Python loop, the control commands, the helper's side ---- */
static PyObject *py_call(PyObject *self, PyObject *args)
{
    int kind;
    unsigned long long op, values;
    double t = 0.0, dt = 0.0;
    int st;
    if (!PyArg_ParseTuple(args, "iKK|dd", &kind, &op, &values, &t, &dt))
        return NULL;
    IsoOp *o = (IsoOp *)(uintptr_t)op;
    Py_BEGIN_ALLOW_THREADS
    if (kind == IT_SET)
        st = iso_set(o, NULL, (size_t)o->n, (double *)(uintptr_t)values);
    else if (kind == IT_GET)
        st = iso_get(o, NULL, (size_t)o->n, (double *)(uintptr_t)values);
    else
        st = iso_step(o, t, dt, 1);
    Py_END_ALLOW_THREADS
    return PyLong_FromLong(st);
}

static PyObject *py_control(PyObject *self, PyObject *args)
{
    unsigned long long m;
    int r;
    if (!PyArg_ParseTuple(args, "K", &m))
        return NULL;
    Py_BEGIN_ALLOW_THREADS
    Master *mm = (Master *)(uintptr_t)m;
    r = mm->pending ? settle_one(mm) : 0;    /* a control message never overtakes a step */
    r = r >= ISO_DEAD ? r : roundtrip(mm, CMD_CONTROL);
    Py_END_ALLOW_THREADS
    return PyLong_FromLong(r);
}

static PyObject *py_settle(PyObject *self, PyObject *args)
{
    unsigned long long g;
    int r;
    if (!PyArg_ParseTuple(args, "K", &g))
        return NULL;
    Py_BEGIN_ALLOW_THREADS
    r = settle_group((Group *)(uintptr_t)g);
    Py_END_ALLOW_THREADS
    return PyLong_FromLong(r);
}

static PyObject *py_settle_one(PyObject *self, PyObject *args)
{
    unsigned long long m;
    int r;
    if (!PyArg_ParseTuple(args, "K", &m))
        return NULL;
    Py_BEGIN_ALLOW_THREADS
    r = settle_one((Master *)(uintptr_t)m);
    Py_END_ALLOW_THREADS
    return PyLong_FromLong(r);
}

typedef struct {
    pid_t parent;
} HelperCheck;

static int helper_check(void *arg)
{
    return getppid() != ((HelperCheck *)arg)->parent ? -1 : 0;
}

/* wait_command(chan, parent pid, spin s) -> the command, or -1 when the master is gone */
static PyObject *py_wait_command(PyObject *self, PyObject *args)
{
    unsigned long long a;
    unsigned int last;
    double spin;
    int r;
    HelperCheck hc;
    if (!PyArg_ParseTuple(args, "KIid", &a, &last, &hc.parent, &spin))
        return NULL;
    Chan *ch = (Chan *)(uintptr_t)a;
    Py_BEGIN_ALLOW_THREADS
    r = wait_change(&ch->cmd_seq, last, &ch->helper_sleeps, spin, 0.5, helper_check, &hc);
    Py_END_ALLOW_THREADS
    if (r)
        return Py_BuildValue("(iI)", -1, last);
    return Py_BuildValue("(iI)", ch->cmd, LOAD(ch->cmd_seq));
}

static PyObject *py_part(PyObject *self, PyObject *args)
{
    unsigned long long a;
    if (!PyArg_ParseTuple(args, "K", &a))
        return NULL;
    Chan *ch = (Chan *)(uintptr_t)a;
    STORE(ch->part_seq, LOAD(ch->cmd_seq));
    if (LOAD(ch->master_sleeps))
        futex_wake(&ch->part_seq);
    Py_RETURN_NONE;
}

static PyObject *py_done(PyObject *self, PyObject *args)
{
    unsigned long long a;
    if (!PyArg_ParseTuple(args, "K", &a))
        return NULL;
    Chan *ch = (Chan *)(uintptr_t)a;
    STORE(ch->done_seq, LOAD(ch->cmd_seq));
    if (LOAD(ch->master_sleeps))
        futex_wake(&ch->done_seq);
    Py_RETURN_NONE;
}

static void answer(uint32_t *word, Chan *ch)
{
    STORE(*word, LOAD(ch->cmd_seq));
    if (LOAD(ch->master_sleeps))
        futex_wake(word);
}

/* plan.run_items(items, n, first, status, cur, start, t, dt): None, or the failure */
static PyObject *run_items(PyObject *plan, unsigned long long a[4], Py_ssize_t n, Py_ssize_t start, double t,
                           double dt)
{
    return PyObject_CallMethod(plan, "run_items", "KnKKKndd", a[0], n, a[1], a[2], a[3], start, t, dt);
}

/* serve_ticks(chan, last seq, parent pid, spin s, plan, items, first, status, cur) -> (command, seq)
 * or (-2, seq, failure, stage): the helper's tick commands answered in C, each item run by the
 * plan (_fmiplan.c), with no Python in between. Returns on a control command (its number), when
 * the master is gone (-1), or when a queued call failed (-2: the Python side writes its records
 * and answers; stage 0: before the split, 1: after it, 2: no split). */
static PyObject *py_serve_ticks(PyObject *self, PyObject *args)
{
    unsigned long long a, addr[4];
    unsigned int last;
    double spin;
    PyObject *plan;
    HelperCheck hc;
    if (!PyArg_ParseTuple(args, "KIidOKKKK", &a, &last, &hc.parent, &spin, &plan, &addr[0], &addr[1], &addr[2],
                          &addr[3]))
        return NULL;
    Chan *ch = (Chan *)(uintptr_t)a;
    for (;;) {
        int r;
        Py_BEGIN_ALLOW_THREADS
        r = wait_change(&ch->cmd_seq, last, &ch->helper_sleeps, spin, 0.5, helper_check, &hc);
        Py_END_ALLOW_THREADS
        if (r)
            return Py_BuildValue("(iI)", -1, last);
        last = LOAD(ch->cmd_seq);
        if (ch->cmd != CMD_TICK)
            return Py_BuildValue("(iI)", ch->cmd, last);
        Py_ssize_t n = ch->n_items, split = ch->split;
        int stage = split ? 0 : 2;
        PyObject *res = run_items(plan, addr, split ? split : n, 0, ch->t, ch->dt);
        if (res == Py_None && split) {
            Py_DECREF(res);
            answer(&ch->part_seq, ch);
            stage = 1;
            res = run_items(plan, addr, n, split, ch->t, ch->dt);
        }
        if (res == NULL)
            return NULL;
        if (res != Py_None) {
            PyObject *out = Py_BuildValue("(iIOi)", -2, last, res, stage);
            Py_DECREF(res);
            return out;
        }
        Py_DECREF(res);
        answer(&ch->done_seq, ch);
    }
}

static PyObject *py_addresses(PyObject *self, PyObject *noargs)
{
    return Py_BuildValue("(KKK)", (unsigned long long)(uintptr_t)iso_set, (unsigned long long)(uintptr_t)iso_get,
                         (unsigned long long)(uintptr_t)iso_step);
}

static PyObject *py_layout(PyObject *self, PyObject *noargs)
{
    return Py_BuildValue("{s:n,s:n,s:n,s:n,s:n,s:n,s:n,s:n,s:n,s:n,s:n,s:n}", "size", (Py_ssize_t)sizeof(Chan),
                         "cmd_seq", (Py_ssize_t)offsetof(Chan, cmd_seq), "cmd", (Py_ssize_t)offsetof(Chan, cmd),
                         "n_items", (Py_ssize_t)offsetof(Chan, n_items), "cur_item", (Py_ssize_t)offsetof(Chan, cur_item),
                         "fail_item", (Py_ssize_t)offsetof(Chan, fail_item), "t", (Py_ssize_t)offsetof(Chan, t),
                         "dt", (Py_ssize_t)offsetof(Chan, dt), "items", (Py_ssize_t)offsetof(Chan, items),
                         "status", (Py_ssize_t)offsetof(Chan, status), "max_items", (Py_ssize_t)MAX_ITEMS,
                         "split", (Py_ssize_t)offsetof(Chan, split));
}

static PyMethodDef methods[] = {
    {"call", py_call, METH_VARARGS, "call(kind, op, values[, t, dt]) -> status: iso_set/iso_get/iso_step"},
    {"control", py_control, METH_VARARGS, "control(master) -> 0 or ISO_*: a control command's round trip"},
    {"settle", py_settle, METH_VARARGS, "settle(group) -> 0 or ISO_GROUP: wait for every step posted"},
    {"settle_one", py_settle_one, METH_VARARGS, "settle_one(master) -> the status of its step posted, 0 if none"},
    {"wait_command", py_wait_command, METH_VARARGS,
     "wait_command(chan, last seq, parent pid, spin s) -> (command, seq); command -1 when the parent is gone"},
    {"done", py_done, METH_VARARGS, "done(chan): the helper's answer"},
    {"part", py_part, METH_VARARGS, "part(chan): the helper's answer to the items before the split"},
    {"serve_ticks", py_serve_ticks, METH_VARARGS,
     "serve_ticks(chan, last seq, parent pid, spin s, plan, items, first, status, cur) -> (command, seq) or "
     "(-2, seq, failure, stage): tick commands answered in C until a control command or a failure"},
    {"addresses", py_addresses, METH_NOARGS, "(iso_set, iso_get, iso_step) as addresses"},
    {"layout", py_layout, METH_NOARGS, "the header's size and field offsets"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_fmiiso", "Out-of-process components' shared-memory channel (orchestration/master/isolated.py).",
    -1, methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__fmiiso(void)
{
    return PyModule_Create(&module);
}
