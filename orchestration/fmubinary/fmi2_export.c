/* marine-fmu's FMI 2.0 co-simulation export library for PythonFMU slaves.
 *
 * `orchestration.build` packs every FMU with `pythonfmu build` and then puts this library in the
 * place of PythonFMU's own binary (binaries/linux64/<model>.so). The Python side stays
 * PythonFMU's: the slave is the `pythonfmu.Fmi2Slave` subclass of the face module named by
 * resources/slavemodule.txt, called with the same methods and arguments as PythonFMU's library
 * calls it. What this library does differently (docs/fmi-notes.md, "Our export library"):
 *
 * - Loading. Nothing is linked against libpython. In a process that already runs Python (FMPy,
 *   our master, pytest) the interpreter there is used as it is. In any other process the first
 *   fmi2Instantiate finds a Python, in this order: $MARINE_FMU_PYTHON (an interpreter; when set,
 *   the only one tried), the interpreter recorded at build time (resources/export_python.txt),
 *   $PYTHONHOME/bin/python3, the first python3 on PATH. It asks that interpreter for its version,
 *   its libpython and its sys.path (a venv's python gives the venv's site-packages), dlopens the
 *   libpython with RTLD_GLOBAL, starts it with that interpreter as its program and its sys.path,
 *   and releases the GIL. Every CPython function is resolved with dlsym, so one binary serves
 *   every Python 3 version (3.10 and later: the standard, not the free-threaded, build).
 *   When none is usable fmi2Instantiate logs one Fatal message saying what was looked for and
 *   returns NULL.
 * - Exit. No C++, no threads, no static destructors, no library destructor. An interpreter this
 *   library started is finalised by an exit handler (the library is then pinned so the handler
 *   outlives a dlclose); an interpreter the host started is left to the host. After finalisation
 *   every FMI call returns Error without touching Python.
 * - Strictness. Value references are checked against the slave's registered variables (type,
 *   causality, variability) and every call against the FMI 2.0 co-simulation state machine;
 *   violations return fmi2Error with a message naming the reference or the state. A Python
 *   exception returns fmi2Error with its message and leaves the instance safe to free.
 * - Cost. The slave's methods are looked up once per instance; the value-reference tuple of a
 *   call is built once and reused while the host sends the same references; values go in a
 *   reused list; the log queue is looked at by its length. No format strings per call.
 */
#include "pyembed.h"

#include "fmi2Functions.h"

/* The Python half of the library: run once per process and library copy, in a dict of its own. */
static const char BOOTSTRAP[] =
    "import sys\n"
    "def make(resources, instance_name, visible):\n"
    "    # the face module named by slavemodule.txt, imported once (PythonFMU: findClass)\n"
    "    if resources not in sys.path:\n"
    "        sys.path.insert(0, resources)\n"
    "    with open(resources + '/slavemodule.txt') as f:\n"
    "        name = f.readline().strip()\n"
    "    module = sys.modules.get(name)\n"
    "    if module is None:\n"
    "        import importlib\n"
    "        module = importlib.import_module(name)\n"
    "    best, depth = None, 0\n"
    "    for value in list(vars(module).values()):\n"
    "        if isinstance(value, type):\n"
    "            for i, base in enumerate(value.__mro__):\n"
    "                if base.__name__ == 'Fmi2Slave' and i > depth:\n"
    "                    best, depth = value, i\n"
    "    if best is None:\n"
    "        raise ImportError(f'module {name} ({resources}) defines no pythonfmu.Fmi2Slave subclass')\n"
    "    slave = best(instance_name=instance_name, resources=resources, visible=bool(visible))\n"
    "    table = variables(resources, slave)\n"
    "    methods = tuple(getattr(slave, m) for m in ('set_real', 'get_real', 'set_integer', 'get_integer',\n"
    "        'set_boolean', 'get_boolean', 'set_string', 'get_string', 'do_step', 'setup_experiment',\n"
    "        'enter_initialization_mode', 'exit_initialization_mode', 'terminate', '_get_fmu_state',\n"
    "        '_set_fmu_state'))\n"
    "    categories = tuple(getattr(slave, 'log_categories', {}) or ())\n"
    "    return slave, methods, slave._get_log_queue(), table, categories\n"
    "_MD = {}\n"
    "def variables(resources, slave):\n"
    "    # what the host was told: the model description beside resources/ (else the slave's vars)\n"
    "    import os\n"
    "    kinds = {'Real': 1, 'Integer': 2, 'Enumeration': 2, 'Boolean': 3, 'String': 4}\n"
    "    md = os.path.join(os.path.dirname(resources), 'modelDescription.xml')\n"
    "    try:\n"
    "        key = (md, os.stat(md).st_mtime_ns)\n"
    "    except OSError:\n"
    "        key = None\n"
    "    if key is not None:\n"
    "        if key not in _MD:\n"
    "            import xml.etree.ElementTree as ET\n"
    "            rows = []\n"
    "            for sv in ET.parse(md).getroot().iter('ScalarVariable'):\n"
    "                kind = next((kinds[c.tag] for c in sv if c.tag in kinds), 0)\n"
    "                rows.append((int(sv.get('valueReference')), kind, sv.get('causality', 'local'),\n"
    "                             sv.get('variability', 'continuous'), sv.get('name', '?')))\n"
    "            _MD[key] = tuple(rows)\n"
    "        return _MD[key]\n"
    "    # a host may extract only binaries/ and resources/ (FMPy's simulate_fmu); None: no table\n"
    "    rows = tuple((int(vr), kinds.get(type(v).__name__, 0), str(getattr(v.causality, 'name', '')),\n"
    "                  str(getattr(v.variability, 'name', '')), str(v.name)) for vr, v in slave.vars.items())\n"
    "    return rows or None\n"
    "def drain(queue):\n"
    "    out = [(int(m.status), m.category, str(m.msg)) for m in queue]\n"
    "    del queue[:len(out)]\n"
    "    return out\n"
    "def describe(exc):\n"
    "    import traceback\n"
    "    return ''.join(traceback.format_exception_only(type(exc), exc)).strip()\n"
    "def to_bytes(slave, state):\n"
    "    return type(slave)._fmu_state_to_bytes(state)\n"
    "def from_bytes(slave, data):\n"
    "    return type(slave)._fmu_state_from_bytes(data)\n";

/* ---- one instance ------------------------------------------------------------------------------ */

enum { S_INSTANTIATED, S_INIT, S_STEP_COMPLETE, S_STEP_FAILED, S_TERMINATED, S_ERROR, S_FATAL };
static const char *STATE_NAME[] = {"instantiated", "initialization mode", "step complete", "step failed",
                                   "terminated", "error", "fatal"};
#define IN(...) (in_states(I->state, (int[]){__VA_ARGS__, -1}))

enum { M_SET_REAL, M_GET_REAL, M_SET_INT, M_GET_INT, M_SET_BOOL, M_GET_BOOL, M_SET_STR, M_GET_STR,
       M_DO_STEP, M_SETUP, M_ENTER_INIT, M_EXIT_INIT, M_TERMINATE, M_GET_STATE, M_SET_STATE, M_COUNT };
enum { T_NONE, T_REAL, T_INTEGER, T_BOOLEAN, T_STRING };
static const char *TYPE_NAME[] = {"", "Real", "Integer", "Boolean", "String"};
/* how a variable may be set (FMI 2.0 co-simulation, section 4.2.4) */
enum { SET_NEVER, SET_BEFORE_INIT_END, SET_ALWAYS };

typedef struct {
    fmi2ValueReference *vrs;
    size_t n;
    PyObject *tuple; /* the vrs as a tuple of ints, handed to the slave */
} VrCache;

typedef struct {
    char *name;
    char *resources;
    fmi2CallbackFunctions cb;
    int logging_on;
    char **categories; /* fmi2SetDebugLogging's filter (NULL: every category) */
    size_t ncategories;
    int state;
    double last_ok_time;
    int wants_terminate;
    int visible;
    PyObject *slave, *queue, *m[M_COUNT];
    int checked;            /* value references are checked against the table below */
    size_t nvars;           /* largest value reference + 1 */
    unsigned char *vtype;   /* per value reference: T_* */
    unsigned char *vset;    /* per value reference: SET_* */
    char **vname;
    VrCache cache[8];       /* per type: set (2k), get (2k + 1) */
    PyObject *vals[4];      /* a reused list of values per type, for sets */
    PyObject *strings;      /* what the last fmi2GetString returned (kept until the next call) */
} Inst;

static int in_states(int s, const int *allowed)
{
    for (; *allowed >= 0; allowed++)
        if (s == *allowed)
            return 1;
    return 0;
}

/* Deliver one message to the host's logger. FMI's message is a format string: '%' is doubled.
 * Messages of status Warning and worse always go out; OK-status ones only with logging on and, if
 * fmi2SetDebugLogging gave categories, in one of them. */
static void emit(Inst *I, const char *instance, fmi2CallbackFunctions *cb, int logging_on, fmi2Status status,
                 const char *category, const char *msg)
{
    if (!cb || !cb->logger)
        return;
    if (I && status < fmi2Warning) {
        if (!I->logging_on)
            return;
        if (I->categories) {
            size_t k;
            for (k = 0; k < I->ncategories; k++)
                if (category && !strcmp(I->categories[k], category))
                    break;
            if (k == I->ncategories)
                return;
        }
    } else if (!I && status < fmi2Warning && !logging_on) {
        return;
    }
    size_t n = 0, len = strlen(msg);
    char stackbuf[1024], *buf = len * 2 + 1 <= sizeof stackbuf ? stackbuf : malloc(len * 2 + 1);
    if (!buf)
        return;
    for (const char *p = msg; *p; p++) {
        if (*p == '%')
            buf[n++] = '%';
        buf[n++] = *p;
    }
    buf[n] = 0;
    if (!category)
        category = status == fmi2OK ? "logAll" : status == fmi2Warning ? "logStatusWarning"
                 : status == fmi2Discard ? "logStatusDiscard" : status == fmi2Error ? "logStatusError"
                 : "logStatusFatal";
    cb->logger(cb->componentEnvironment, instance ? instance : "", status, category, buf);
    if (buf != stackbuf)
        free(buf);
}

static fmi2Status logf_(Inst *I, fmi2Status status, const char *fmt, ...)
{
    char msg[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    emit(I, I->name, &I->cb, I->logging_on, status, NULL, msg);
    return status;
}

/* ---- calls into the slave ------------------------------------------------------------------------ */

/* With the GIL held: deliver what the slave logged; returns the worst status among them. */
static fmi2Status drain(Inst *I)
{
    fmi2Status worst = fmi2OK;
    Py_ssize_t n = I->queue ? py.ListSize(I->queue) : 0;
    if (n <= 0) {
        if (n < 0)
            py.ErrClear();
        return fmi2OK;
    }
    PyObject *msgs = py.CallObjArgs(g_drain, I->queue, NULL);
    if (!msgs) {
        py.ErrClear();
        return fmi2OK;
    }
    Py_ssize_t m = py.ListSize(msgs);
    for (Py_ssize_t k = 0; k < m; k++) {
        PyObject *item = py.ListGetItem(msgs, k);
        long st = py.LongAsLong(py.TupleGetItem(item, 0));
        PyObject *cat = py.TupleGetItem(item, 1);
        const char *category = cat && cat != py.None ? py.UnicodeAsUTF8AndSize(cat, NULL) : NULL;
        const char *text = py.UnicodeAsUTF8AndSize(py.TupleGetItem(item, 2), NULL);
        if (st < fmi2OK || st > fmi2Fatal)
            st = fmi2Error;
        emit(I, I->name, &I->cb, I->logging_on, (fmi2Status)st, category, text ? text : "");
        if (st > (long)worst && st != fmi2Pending)
            worst = (fmi2Status)st;
        py.ErrClear();
    }
    py.DecRef(msgs);
    return worst;
}

/* With the GIL held, after a call that returned NULL: log the exception, Error state. */
static fmi2Status python_failed(Inst *I, const char *call)
{
    char text[1536];
    exception_text(text, sizeof text);
    drain(I);
    I->state = S_ERROR;
    return logf_(I, fmi2Error, "%s: the slave raised %s", call, text);
}

/* The result of a call: an Error-status message logged by the slave during it makes it Error. */
static fmi2Status after_call(Inst *I, fmi2Status st)
{
    fmi2Status logged = drain(I);
    if (logged >= fmi2Error && st < fmi2Error) {
        st = fmi2Error;
        I->state = S_ERROR;
    }
    return st;
}

static PyObject *vr_tuple(Inst *I, int slot, const fmi2ValueReference *vr, size_t nvr)
{
    VrCache *c = &I->cache[slot];
    if (c->tuple && c->n == nvr && (nvr == 0 || !memcmp(c->vrs, vr, nvr * sizeof *vr)))
        return c->tuple;
    PyObject *t = py.TupleNew((Py_ssize_t)nvr);
    if (!t)
        return NULL;
    for (size_t k = 0; k < nvr; k++)
        py.TupleSetItem(t, (Py_ssize_t)k, py.LongFromLong((long)vr[k]));
    fmi2ValueReference *copy = malloc((nvr ? nvr : 1) * sizeof *vr);
    if (!copy) {
        py.DecRef(t);
        return NULL;
    }
    memcpy(copy, vr, nvr * sizeof *vr);
    if (c->tuple)
        py.DecRef(c->tuple);
    free(c->vrs);
    c->vrs = copy;
    c->n = nvr;
    c->tuple = t;
    return t;
}

/* A list of nvr items to fill, reused while nobody else holds it. */
static PyObject *value_list(Inst *I, int type, size_t nvr)
{
    PyObject *l = I->vals[type - 1];
    if (l && py.ListSize(l) == (Py_ssize_t)nvr && *(Py_ssize_t *)l == 1)
        return l;
    if (l)
        py.DecRef(l);
    I->vals[type - 1] = l = py.ListNew((Py_ssize_t)nvr);
    return l;
}

#define INST(c, call)                                                  \
    Inst *I = (Inst *)(c);                                             \
    if (!I)                                                            \
        return fmi2Error;                                              \
    if (g_gone)                                                        \
        return fmi2Error;

static fmi2Status wrong_state(Inst *I, const char *call)
{
    return logf_(I, fmi2Error, "%s is not allowed in state %s", call, STATE_NAME[I->state]);
}

static fmi2Status check_vrs(Inst *I, const char *call, int type, const fmi2ValueReference *vr, size_t nvr, int set)
{
    if (nvr && !vr)
        return logf_(I, fmi2Error, "%s: null value-reference array for %zu values", call, nvr);
    for (size_t k = 0; k < nvr && I->checked; k++) {
        fmi2ValueReference r = vr[k];
        if (r >= I->nvars || I->vtype[r] == T_NONE)
            return logf_(I, fmi2Error, "%s: value reference %u is not a variable of this FMU", call, r);
        if (I->vtype[r] != type)
            return logf_(I, fmi2Error, "%s: value reference %u (%s) is of type %s, not %s", call, r,
                         I->vname[r], TYPE_NAME[I->vtype[r]], TYPE_NAME[type]);
        if (set) {
            int how = I->vset[r];
            if (how == SET_NEVER)
                return logf_(I, fmi2Error, "%s: value reference %u (%s) cannot be set: only inputs and "
                             "parameters can", call, r, I->vname[r]);
            if (how == SET_BEFORE_INIT_END && !IN(S_INSTANTIATED, S_INIT))
                return logf_(I, fmi2Error, "%s: value reference %u (%s) can be set only before "
                             "fmi2ExitInitializationMode (state: %s)", call, r, I->vname[r], STATE_NAME[I->state]);
        }
    }
    return fmi2OK;
}

/* ---- FMI 2.0 functions -------------------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

static char *resource_path(const char *uri)
{
    if (!uri)
        return NULL;
    const char *p = uri;
    if (!strncmp(p, "file://localhost/", 17))
        p += 16;
    else if (!strncmp(p, "file:///", 8))
        p += 7;
    else if (!strncmp(p, "file:/", 6))
        p += 5;
    char *out = malloc(strlen(p) + 1), *o = out;
    if (!out)
        return NULL;
    for (; *p; p++) {
        unsigned hi, lo;
        if (p[0] == '%' && sscanf(p + 1, "%1x%1x", &hi, &lo) == 2) {
            *o++ = (char)(hi * 16 + lo);
            p += 2;
        } else {
            *o++ = *p;
        }
    }
    *o = 0;
    size_t n = strlen(out);
    while (n > 1 && out[n - 1] == '/')
        out[--n] = 0;
    return out;
}

static void free_inst(Inst *I, int have_gil)
{
    if (!I)
        return;
    if (g_ready && !g_gone) {
        PyGILState_STATE gil = 0;
        if (!have_gil)
            gil = py.GILEnsure();
        for (int k = 0; k < M_COUNT; k++)
            if (I->m[k])
                py.DecRef(I->m[k]);
        for (int k = 0; k < 8; k++)
            if (I->cache[k].tuple)
                py.DecRef(I->cache[k].tuple);
        for (int k = 0; k < 4; k++)
            if (I->vals[k])
                py.DecRef(I->vals[k]);
        if (I->strings)
            py.DecRef(I->strings);
        if (I->queue)
            py.DecRef(I->queue);
        if (I->slave)
            py.DecRef(I->slave);
        if (!have_gil)
            py.GILRelease(gil);
    }
    for (int k = 0; k < 8; k++)
        free(I->cache[k].vrs);
    for (size_t k = 0; k < I->nvars; k++)
        free(I->vname ? I->vname[k] : NULL);
    for (size_t k = 0; k < I->ncategories; k++)
        free(I->categories[k]);
    free(I->categories);
    free(I->vname);
    free(I->vtype);
    free(I->vset);
    free(I->name);
    free(I->resources);
    free(I);
}

/* With the GIL held: create the slave and read its variables; -1 with the error logged. */
static int make_slave(Inst *I)
{
    PyObject *res = py.UnicodeDecodeFSDefault(I->resources);
    PyObject *name = py.UnicodeFromString(I->name);
    PyObject *vis = py.BoolFromLong(I->visible);
    PyObject *r = res && name && vis ? py.CallObjArgs(g_make, res, name, vis, NULL) : NULL;
    if (res)
        py.DecRef(res);
    if (name)
        py.DecRef(name);
    if (vis)
        py.DecRef(vis);
    if (!r) {
        char text[1536];
        exception_text(text, sizeof text);
        logf_(I, fmi2Fatal, "fmi2Instantiate: cannot create the slave of %s: %s", I->resources, text);
        return -1;
    }
    I->slave = py.TupleGetItem(r, 0);
    py.IncRef(I->slave);
    PyObject *methods = py.TupleGetItem(r, 1);
    for (int k = 0; k < M_COUNT; k++) {
        I->m[k] = py.TupleGetItem(methods, k);
        py.IncRef(I->m[k]);
    }
    I->queue = py.TupleGetItem(r, 2);
    py.IncRef(I->queue);
    PyObject *table = py.TupleGetItem(r, 3);
    /* no table (no model description beside resources/ and no registered variables): the value
     * references are left to the slave to check */
    I->checked = table != py.None;
    Py_ssize_t n = I->checked ? py.TupleSize(table) : 0;
    size_t nvars = 0;
    for (Py_ssize_t k = 0; k < n; k++) {
        long vr = py.LongAsLong(py.TupleGetItem(py.TupleGetItem(table, k), 0));
        if (vr >= 0 && (size_t)vr + 1 > nvars)
            nvars = (size_t)vr + 1;
    }
    I->nvars = nvars;
    I->vtype = calloc(nvars + 1, 1);
    I->vset = calloc(nvars + 1, 1);
    I->vname = calloc(nvars + 1, sizeof(char *));
    for (Py_ssize_t k = 0; k < n && I->vtype; k++) {
        PyObject *row = py.TupleGetItem(table, k);
        long vr = py.LongAsLong(py.TupleGetItem(row, 0));
        if (vr < 0)
            continue;
        I->vtype[vr] = (unsigned char)py.LongAsLong(py.TupleGetItem(row, 1));
        const char *caus = py.UnicodeAsUTF8AndSize(py.TupleGetItem(row, 2), NULL);
        const char *var = py.UnicodeAsUTF8AndSize(py.TupleGetItem(row, 3), NULL);
        const char *vname = py.UnicodeAsUTF8AndSize(py.TupleGetItem(row, 4), NULL);
        free(I->vname[vr]);
        I->vname[vr] = dupstr(vname ? vname : "?");
        int how = SET_NEVER;
        if (var && strcmp(var, "constant") != 0 && caus) {
            if (!strcmp(caus, "input"))
                how = SET_ALWAYS;
            else if (!strcmp(caus, "parameter"))
                how = !strcmp(var, "tunable") ? SET_ALWAYS : SET_BEFORE_INIT_END;
        }
        I->vset[vr] = (unsigned char)how;
    }
    PyObject *cats = py.TupleGetItem(r, 4);
    (void)cats;
    py.DecRef(r);
    py.ErrClear();
    return 0;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)fmuGUID;
    fmi2CallbackFunctions cb;
    memset(&cb, 0, sizeof cb);
    if (functions)
        cb = *functions;
    if (fmuType != fmi2CoSimulation) {
        emit(NULL, instanceName, &cb, 1, fmi2Fatal, NULL,
             "fmi2Instantiate: this FMU supports co-simulation only (fmuType = fmi2CoSimulation)");
        return NULL;
    }
    char *resources = resource_path(fmuResourceLocation);
    if (!resources || !*resources) {
        emit(NULL, instanceName, &cb, 1, fmi2Fatal, NULL, "fmi2Instantiate: no fmuResourceLocation given");
        free(resources);
        return NULL;
    }
    char err[4096];
    int rc = 0;
    /* once Python is ready, no lock: a thread holding the GIL must never wait here for one that
     * holds the lock and waits for the GIL */
    if (!__atomic_load_n(&g_ready, __ATOMIC_ACQUIRE)) {
        pthread_mutex_lock(&g_lock);
        rc = ensure_python(resources, BOOTSTRAP, err, sizeof err);
        pthread_mutex_unlock(&g_lock);
    }
    if (rc < 0) {
        emit(NULL, instanceName, &cb, 1, fmi2Fatal, NULL, err);
        free(resources);
        return NULL;
    }
    Inst *I = calloc(1, sizeof *I);
    if (!I) {
        free(resources);
        return NULL;
    }
    I->name = dupstr(instanceName ? instanceName : "");
    I->resources = resources;
    I->cb = cb;
    I->logging_on = loggingOn != fmi2False;
    I->visible = visible != fmi2False;
    I->state = S_INSTANTIATED;
    I->last_ok_time = 0.0;
    PyGILState_STATE gil = py.GILEnsure();
    if (make_slave(I) < 0) {
        free_inst(I, 1);
        py.GILRelease(gil);
        return NULL;
    }
    /* a slave that reports an Error while being created (the face: another build of components
     * already in this process) is not usable: its message, already delivered, says why */
    fmi2Status logged = drain(I);
    if (logged >= fmi2Error) {
        free_inst(I, 1);
        py.GILRelease(gil);
        return NULL;
    }
    py.GILRelease(gil);
    return I;
}

void fmi2FreeInstance(fmi2Component c)
{
    Inst *I = (Inst *)c;
    if (!I)
        return;
    free_inst(I, 0);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    INST(c, "fmi2SetDebugLogging")
    for (size_t k = 0; k < I->ncategories; k++)
        free(I->categories[k]);
    free(I->categories);
    I->categories = NULL;
    I->ncategories = 0;
    I->logging_on = loggingOn != fmi2False;
    if (nCategories && categories) {
        I->categories = calloc(nCategories, sizeof(char *));
        for (size_t k = 0; I->categories && k < nCategories; k++)
            I->categories[I->ncategories++] = dupstr(categories[k]);
    }
    return fmi2OK;
}

/* A call of a method without arguments of interest; `args` are passed as they are. */
static fmi2Status call_method(Inst *I, int m, const char *call, PyObject *a, PyObject *b, PyObject *d)
{
    PyObject *r = py.CallObjArgs(I->m[m], a, b, d, NULL);
    if (!r)
        return python_failed(I, call);
    py.DecRef(r);
    return after_call(I, fmi2OK);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    INST(c, "fmi2SetupExperiment")
    if (!IN(S_INSTANTIATED))
        return wrong_state(I, "fmi2SetupExperiment");
    PyGILState_STATE gil = py.GILEnsure();
    PyObject *t0 = py.FloatFromDouble(startTime);
    PyObject *t1 = stopTimeDefined ? py.FloatFromDouble(stopTime) : (py.IncRef(py.None), py.None);
    PyObject *tol = toleranceDefined ? py.FloatFromDouble(tolerance) : (py.IncRef(py.None), py.None);
    fmi2Status st = call_method(I, M_SETUP, "fmi2SetupExperiment", t0, t1, tol);
    py.DecRef(t0);
    py.DecRef(t1);
    py.DecRef(tol);
    py.GILRelease(gil);
    if (st == fmi2OK)
        I->last_ok_time = startTime;
    return st;
}

static fmi2Status simple(fmi2Component c, int m, const char *call, int from, int to)
{
    INST(c, call)
    if (I->state != from && !(m == M_TERMINATE && IN(S_STEP_FAILED)))
        return wrong_state(I, call);
    PyGILState_STATE gil = py.GILEnsure();
    fmi2Status st = call_method(I, m, call, NULL, NULL, NULL);
    py.GILRelease(gil);
    if (st <= fmi2Warning)
        I->state = to;
    return st;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    return simple(c, M_ENTER_INIT, "fmi2EnterInitializationMode", S_INSTANTIATED, S_INIT);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    return simple(c, M_EXIT_INIT, "fmi2ExitInitializationMode", S_INIT, S_STEP_COMPLETE);
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    return simple(c, M_TERMINATE, "fmi2Terminate", S_STEP_COMPLETE, S_TERMINATED);
}

fmi2Status fmi2Reset(fmi2Component c)
{
    INST(c, "fmi2Reset")
    if (I->state == S_FATAL)
        return wrong_state(I, "fmi2Reset");
    PyGILState_STATE gil = py.GILEnsure();
    for (int k = 0; k < M_COUNT; k++)
        if (I->m[k])
            py.DecRef(I->m[k]), I->m[k] = NULL;
    for (int k = 0; k < 8; k++) {
        if (I->cache[k].tuple)
            py.DecRef(I->cache[k].tuple);
        I->cache[k].tuple = NULL;
        free(I->cache[k].vrs);
        I->cache[k].vrs = NULL;
        I->cache[k].n = 0;
    }
    if (I->queue)
        py.DecRef(I->queue), I->queue = NULL;
    if (I->slave)
        py.DecRef(I->slave), I->slave = NULL;
    for (size_t k = 0; k < I->nvars; k++)
        free(I->vname[k]);
    free(I->vname);
    free(I->vtype);
    free(I->vset);
    I->vname = NULL, I->vtype = I->vset = NULL, I->nvars = 0;
    fmi2Status st = fmi2OK;
    if (make_slave(I) < 0) {
        I->state = S_FATAL;
        st = fmi2Fatal;
    } else {
        st = after_call(I, fmi2OK);
        I->state = st <= fmi2Warning ? S_INSTANTIATED : S_ERROR;
        I->wants_terminate = 0;
        I->last_ok_time = 0.0;
    }
    py.GILRelease(gil);
    return st;
}

static fmi2Status set_values(fmi2Component c, int type, int m, const char *call, const fmi2ValueReference vr[],
                             size_t nvr, const void *values)
{
    INST(c, call)
    if (!IN(S_INSTANTIATED, S_INIT, S_STEP_COMPLETE))
        return wrong_state(I, call);
    if (check_vrs(I, call, type, vr, nvr, 1) != fmi2OK)
        return fmi2Error;
    if (nvr && !values)
        return logf_(I, fmi2Error, "%s: null value array for %zu values", call, nvr);
    if (nvr == 0)
        return fmi2OK;
    PyGILState_STATE gil = py.GILEnsure();
    fmi2Status st;
    PyObject *vrs = vr_tuple(I, 2 * (type - 1), vr, nvr);
    PyObject *vals = vrs ? value_list(I, type, nvr) : NULL;
    if (!vals) {
        st = python_failed(I, call);
        goto done;
    }
    for (size_t k = 0; k < nvr; k++) {
        PyObject *v;
        switch (type) {
        case T_REAL: v = py.FloatFromDouble(((const fmi2Real *)values)[k]); break;
        case T_INTEGER: v = py.LongFromLong(((const fmi2Integer *)values)[k]); break;
        case T_BOOLEAN: v = py.BoolFromLong(((const fmi2Boolean *)values)[k] != fmi2False); break;
        default: {
            const char *s = ((const fmi2String *)values)[k];
            v = py.UnicodeFromString(s ? s : "");
        }
        }
        if (!v) {
            st = python_failed(I, call);
            goto done;
        }
        py.ListSetItem(vals, (Py_ssize_t)k, v);
    }
    PyObject *r = py.CallObjArgs(I->m[m], vrs, vals, NULL);
    if (!r) {
        st = python_failed(I, call);
        goto done;
    }
    py.DecRef(r);
    st = after_call(I, fmi2OK);
done:
    py.GILRelease(gil);
    return st;
}

static fmi2Status get_values(fmi2Component c, int type, int m, const char *call, const fmi2ValueReference vr[],
                             size_t nvr, void *values)
{
    INST(c, call)
    if (!IN(S_INIT, S_STEP_COMPLETE, S_STEP_FAILED, S_TERMINATED, S_ERROR))
        return wrong_state(I, call);
    if (check_vrs(I, call, type, vr, nvr, 0) != fmi2OK)
        return fmi2Error;
    if (nvr && !values)
        return logf_(I, fmi2Error, "%s: null value array for %zu values", call, nvr);
    if (nvr == 0)
        return fmi2OK;
    PyGILState_STATE gil = py.GILEnsure();
    fmi2Status st = fmi2OK;
    PyObject *vrs = vr_tuple(I, 2 * (type - 1) + 1, vr, nvr);
    PyObject *r = vrs ? py.CallObjArgs(I->m[m], vrs, NULL) : NULL;
    if (!r) {
        st = python_failed(I, call);
        goto done;
    }
    Py_ssize_t n = py.ListSize(r);
    if (n < 0) { /* not a list: make it one */
        py.ErrClear();
        PyObject *list = py.SequenceList(r);
        py.DecRef(r);
        if (!list) {
            st = python_failed(I, call);
            goto done;
        }
        r = list;
        n = py.ListSize(r);
    }
    if ((size_t)n != nvr) {
        py.DecRef(r);
        drain(I);
        I->state = S_ERROR;
        st = logf_(I, fmi2Error, "%s: the slave returned %zd values for %zu value references", call, n, nvr);
        goto done;
    }
    if (type == T_STRING) {
        if (I->strings)
            py.DecRef(I->strings);
        I->strings = py.ListNew(0);
    }
    for (size_t k = 0; k < nvr; k++) {
        PyObject *v = py.ListGetItem(r, (Py_ssize_t)k);
        switch (type) {
        case T_REAL: ((fmi2Real *)values)[k] = py.FloatAsDouble(v); break;
        case T_INTEGER: ((fmi2Integer *)values)[k] = (fmi2Integer)py.LongAsLong(v); break;
        case T_BOOLEAN: ((fmi2Boolean *)values)[k] = py.IsTrue(v) > 0 ? fmi2True : fmi2False; break;
        default: {
            const char *s = py.UnicodeAsUTF8AndSize(v, NULL);
            if (s && I->strings)
                py.ListAppend(I->strings, v);  /* keeps the UTF-8 buffer alive */
            ((fmi2String *)values)[k] = s ? s : "";
        }
        }
        if (py.ErrOccurred()) {
            py.DecRef(r);
            st = python_failed(I, call);
            goto done;
        }
    }
    py.DecRef(r);
    st = after_call(I, fmi2OK);
done:
    py.GILRelease(gil);
    return st;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    return set_values(c, T_REAL, M_SET_REAL, "fmi2SetReal", vr, nvr, value);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    return set_values(c, T_INTEGER, M_SET_INT, "fmi2SetInteger", vr, nvr, value);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    return set_values(c, T_BOOLEAN, M_SET_BOOL, "fmi2SetBoolean", vr, nvr, value);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    return set_values(c, T_STRING, M_SET_STR, "fmi2SetString", vr, nvr, value);
}
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    return get_values(c, T_REAL, M_GET_REAL, "fmi2GetReal", vr, nvr, value);
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    return get_values(c, T_INTEGER, M_GET_INT, "fmi2GetInteger", vr, nvr, value);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    return get_values(c, T_BOOLEAN, M_GET_BOOL, "fmi2GetBoolean", vr, nvr, value);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    return get_values(c, T_STRING, M_GET_STR, "fmi2GetString", vr, nvr, value);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    INST(c, "fmi2DoStep")
    if (I->state != S_STEP_COMPLETE)
        return wrong_state(I, "fmi2DoStep");
    PyGILState_STATE gil = py.GILEnsure();
    fmi2Status st;
    PyObject *t = py.FloatFromDouble(currentCommunicationPoint);
    PyObject *h = py.FloatFromDouble(communicationStepSize);
    PyObject *r = t && h ? py.CallObjArgs(I->m[M_DO_STEP], t, h, NULL) : NULL;
    if (t)
        py.DecRef(t);
    if (h)
        py.DecRef(h);
    if (!r) {
        st = python_failed(I, "fmi2DoStep");
    } else {
        int ok = py.IsTrue(r);
        py.DecRef(r);
        if (ok < 0) {
            st = python_failed(I, "fmi2DoStep");
        } else if (ok) {
            I->last_ok_time = currentCommunicationPoint + communicationStepSize;
            st = after_call(I, fmi2OK);
        } else {
            /* the slave declined the step (the face: with the reason logged): Discard */
            I->last_ok_time = currentCommunicationPoint;
            I->wants_terminate = 1;
            drain(I);
            I->state = S_STEP_FAILED;
            st = fmi2Discard;
        }
    }
    py.GILRelease(gil);
    return st;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    INST(c, "fmi2CancelStep")
    return logf_(I, fmi2Error, "fmi2CancelStep: this FMU steps synchronously; there is no step to cancel");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    INST(c, "fmi2GetStatus")
    (void)s, (void)value;
    return logf_(I, fmi2Discard, "fmi2GetStatus: no status of this kind (the FMU steps synchronously)");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    INST(c, "fmi2GetRealStatus")
    if (s == fmi2LastSuccessfulTime && value) {
        *value = I->last_ok_time;
        return fmi2OK;
    }
    return logf_(I, fmi2Discard, "fmi2GetRealStatus: only fmi2LastSuccessfulTime is available");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    INST(c, "fmi2GetIntegerStatus")
    (void)s, (void)value;
    return logf_(I, fmi2Discard, "fmi2GetIntegerStatus: no integer status is available");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    INST(c, "fmi2GetBooleanStatus")
    if (s == fmi2Terminated && value) {
        *value = I->wants_terminate ? fmi2True : fmi2False;
        return fmi2OK;
    }
    return logf_(I, fmi2Discard, "fmi2GetBooleanStatus: only fmi2Terminated is available");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    INST(c, "fmi2GetStringStatus")
    (void)s, (void)value;
    return logf_(I, fmi2Discard, "fmi2GetStringStatus: no string status is available");
}

/* ---- FMU state -------------------------------------------------------------------------------- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    INST(c, "fmi2GetFMUstate")
    if (I->state == S_FATAL)
        return wrong_state(I, "fmi2GetFMUstate");
    if (!state)
        return logf_(I, fmi2Error, "fmi2GetFMUstate: null state pointer");
    PyGILState_STATE gil = py.GILEnsure();
    fmi2Status st;
    PyObject *r = py.CallObjArgs(I->m[M_GET_STATE], NULL);
    if (!r) {
        st = python_failed(I, "fmi2GetFMUstate");
    } else {
        if (*state) /* FMI: a state given back is overwritten */
            py.DecRef((PyObject *)*state);
        *state = (fmi2FMUstate)r;
        st = after_call(I, fmi2OK);
    }
    py.GILRelease(gil);
    return st;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    INST(c, "fmi2SetFMUstate")
    if (I->state == S_FATAL)
        return wrong_state(I, "fmi2SetFMUstate");
    if (!state)
        return logf_(I, fmi2Error, "fmi2SetFMUstate: null state");
    PyGILState_STATE gil = py.GILEnsure();
    fmi2Status st = call_method(I, M_SET_STATE, "fmi2SetFMUstate", (PyObject *)state, NULL, NULL);
    py.GILRelease(gil);
    if (st <= fmi2Warning && I->state == S_STEP_FAILED) {
        I->state = S_STEP_COMPLETE;
        I->wants_terminate = 0;
    }
    return st;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    INST(c, "fmi2FreeFMUstate")
    if (state && *state) {
        PyGILState_STATE gil = py.GILEnsure();
        py.DecRef((PyObject *)*state);
        py.GILRelease(gil);
        *state = NULL;
    }
    return fmi2OK;
}

static PyObject *state_bytes(Inst *I, fmi2FMUstate state)
{
    return py.CallObjArgs(g_to_bytes, I->slave, (PyObject *)state, NULL);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    INST(c, "fmi2SerializedFMUstateSize")
    if (!state || !size)
        return logf_(I, fmi2Error, "fmi2SerializedFMUstateSize: null state or size");
    PyGILState_STATE gil = py.GILEnsure();
    fmi2Status st;
    PyObject *b = state_bytes(I, state);
    if (!b) {
        st = python_failed(I, "fmi2SerializedFMUstateSize");
    } else {
        *size = (size_t)py.BytesSize(b);
        py.DecRef(b);
        st = after_call(I, fmi2OK);
    }
    py.GILRelease(gil);
    return st;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte serializedState[], size_t size)
{
    INST(c, "fmi2SerializeFMUstate")
    if (!state || (size && !serializedState))
        return logf_(I, fmi2Error, "fmi2SerializeFMUstate: null state or buffer");
    PyGILState_STATE gil = py.GILEnsure();
    fmi2Status st;
    PyObject *b = state_bytes(I, state);
    if (!b) {
        st = python_failed(I, "fmi2SerializeFMUstate");
    } else {
        size_t n = (size_t)py.BytesSize(b);
        if (n > size) {
            st = logf_(I, fmi2Error, "fmi2SerializeFMUstate: the state needs %zu bytes, the buffer has %zu", n, size);
        } else {
            memcpy(serializedState, py.BytesAsString(b), n);
            st = after_call(I, fmi2OK);
        }
        py.DecRef(b);
    }
    py.GILRelease(gil);
    return st;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *state)
{
    INST(c, "fmi2DeSerializeFMUstate")
    if (!state || (size && !serializedState))
        return logf_(I, fmi2Error, "fmi2DeSerializeFMUstate: null state pointer or data");
    PyGILState_STATE gil = py.GILEnsure();
    fmi2Status st;
    PyObject *b = py.BytesFromStringAndSize(serializedState, (Py_ssize_t)size);
    PyObject *r = b ? py.CallObjArgs(g_from_bytes, I->slave, b, NULL) : NULL;
    if (b)
        py.DecRef(b);
    if (!r) {
        st = python_failed(I, "fmi2DeSerializeFMUstate");
    } else {
        *state = (fmi2FMUstate)r;
        st = after_call(I, fmi2OK);
    }
    py.GILRelease(gil);
    return st;
}

/* ---- not supported ------------------------------------------------------------------------------ */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    INST(c, "fmi2GetDirectionalDerivative")
    return logf_(I, fmi2Error, "fmi2GetDirectionalDerivative is not supported by this FMU");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    INST(c, "fmi2SetRealInputDerivatives")
    return logf_(I, fmi2Error, "fmi2SetRealInputDerivatives is not supported (canInterpolateInputs is false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    INST(c, "fmi2GetRealOutputDerivatives")
    return logf_(I, fmi2Error, "fmi2GetRealOutputDerivatives is not supported (maxOutputDerivativeOrder is 0)");
}
