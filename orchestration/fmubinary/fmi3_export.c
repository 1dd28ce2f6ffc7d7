/* marine-fmu's FMI 3.0 co-simulation export library for pythonfmu3 slaves.
 *
 * `orchestration.build --fmi3` packs the FMU with pythonfmu3 and then puts this library in the
 * place of pythonfmu3's own binary (binaries/x86_64-linux/<model>.so). The Python side stays
 * pythonfmu3's: the slave is the `pythonfmu3.Fmi3Slave` subclass of the face module named by
 * resources/slavemodule.txt, called with the methods and arguments pythonfmu3's library uses
 * (get_/set_float64, int32, int64, uint64, boolean, string; enter_/exit_initialization_mode,
 * do_step(t, h), terminate, _get_fmu_state, _set_fmu_state; like pythonfmu3 0.3.4, the start time
 * is not passed to Python).
 *
 * Finding, loading, starting and finalising Python is shared with the FMI 2.0 library
 * (pyembed.h; the order in which a Python is looked for is described in fmi2_export.c). What is
 * FMI 3.0's here:
 * - the co-simulation state machine (Instantiated, Initialization Mode, Step Mode, Terminated,
 *   and the error states) and value references checked against the model description's
 *   variables (type, causality, variability, and whether the state allows setting them);
 *   violations return fmi3Error with a message naming the reference or the state;
 * - Model Exchange, Scheduled Execution, event mode, clocks, binaries and derivatives are not
 *   supported (as in pythonfmu3's library): those calls return fmi3Error with a message;
 * - FMI 3.0's logger has no instance name and its message is not a format string.
 */
#include "pyembed.h"

#include "fmi3Functions.h"

/* The Python half: make, drain, describe, to_bytes, from_bytes (the names pyembed.h looks up). */
static const char BOOTSTRAP[] =
    "import sys\n"
    "def make(resources, instance_name, visible):\n"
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
    "                if base.__name__ == 'Fmi3SlaveBase' and i > depth:\n"
    "                    best, depth = value, i\n"
    "    if best is None:\n"
    "        raise ImportError(f'module {name} ({resources}) defines no pythonfmu3.Fmi3Slave subclass')\n"
    "    slave = best(instance_name=instance_name, resources=resources, visible=bool(visible))\n"
    "    table = variables(resources, slave)\n"
    "    methods = tuple(getattr(slave, m) for m in ('set_float64', 'get_float64', 'set_int32', 'get_int32',\n"
    "        'set_int64', 'get_int64', 'set_uint64', 'get_uint64', 'set_boolean', 'get_boolean', 'set_string',\n"
    "        'get_string', 'do_step', 'enter_initialization_mode', 'exit_initialization_mode', 'terminate',\n"
    "        '_get_fmu_state', '_set_fmu_state'))\n"
    "    return slave, methods, slave._get_log_queue(), table\n"
    "_KINDS = {'Float64': 1, 'Int32': 2, 'Int64': 3, 'Enumeration': 3, 'UInt64': 4, 'Boolean': 5, 'String': 6,\n"
    "          'Float32': 7, 'Int8': 7, 'UInt8': 7, 'Int16': 7, 'UInt16': 7, 'UInt32': 7, 'Binary': 7, 'Clock': 7}\n"
    "_MD = {}\n"
    "def _default_variability(tag):\n"
    "    return 'continuous' if tag.startswith('Float') else 'discrete'\n"
    "def variables(resources, slave):\n"
    "    # rows (vr, kind, causality, variability, name, scalar); the model description beside\n"
    "    # resources/ (what the host was told), else the slave's registered variables\n"
    "    import os\n"
    "    md = os.path.join(os.path.dirname(resources), 'modelDescription.xml')\n"
    "    try:\n"
    "        key = (md, os.stat(md).st_mtime_ns)\n"
    "    except OSError:\n"
    "        key = None\n"
    "    if key is not None:\n"
    "        if key not in _MD:\n"
    "            import xml.etree.ElementTree as ET\n"
    "            rows = []\n"
    "            mv = ET.parse(md).getroot().find('ModelVariables')\n"
    "            for v in (mv if mv is not None else ()):\n"
    "                rows.append((int(v.get('valueReference')), _KINDS.get(v.tag, 7), v.get('causality', 'local'),\n"
    "                             v.get('variability', _default_variability(v.tag)), v.get('name', '?'),\n"
    "                             v.find('Dimension') is None))\n"
    "            _MD[key] = tuple(rows)\n"
    "        return _MD[key]\n"
    "    rows = tuple((int(vr), _KINDS.get(type(v).__name__, 7), str(getattr(v.causality, 'name', '')),\n"
    "                  str(getattr(v.variability, 'name', '')), str(v.name), not getattr(v, 'dimensions', None))\n"
    "                 for vr, v in slave.vars.items())\n"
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

enum { S_INSTANTIATED, S_INIT, S_STEP, S_TERMINATED, S_ERROR, S_FATAL };
static const char *STATE_NAME[] = {"Instantiated", "Initialization Mode", "Step Mode", "Terminated",
                                   "an error state", "a fatal state"};
#define IN(...) (in_states(I->state, (int[]){__VA_ARGS__, -1}))

enum { M_SET_F64, M_GET_F64, M_SET_I32, M_GET_I32, M_SET_I64, M_GET_I64, M_SET_U64, M_GET_U64, M_SET_BOOL,
       M_GET_BOOL, M_SET_STR, M_GET_STR, M_DO_STEP, M_ENTER_INIT, M_EXIT_INIT, M_TERMINATE, M_GET_STATE,
       M_SET_STATE, M_COUNT };
enum { T_NONE, T_FLOAT64, T_INT32, T_INT64, T_UINT64, T_BOOLEAN, T_STRING, T_OTHER, T_COUNT };
static const char *TYPE_NAME[] = {"", "Float64", "Int32", "Int64", "UInt64", "Boolean", "String",
                                  "a type this library does not support"};
/* how a variable may be set (FMI 3.0, section 2.2.10: fmi3Set{VariableType}) */
enum { SET_NEVER, SET_BEFORE_INIT_END, SET_INSTANTIATED_ONLY, SET_ALWAYS };

typedef struct {
    fmi3ValueReference *vrs;
    size_t n;
    PyObject *tuple;
} VrCache;

typedef struct {
    char *name;
    char *resources;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback logger;
    int logging_on;
    char **categories;
    size_t ncategories;
    int state;
    int visible;
    PyObject *slave, *queue, *m[M_COUNT];
    int checked;
    size_t nvars;
    unsigned char *vtype, *vset, *vscalar;
    char **vname;
    VrCache cache[2 * T_COUNT];
    PyObject *vals[T_COUNT];
    PyObject *strings;
} Inst;

static int in_states(int s, const int *allowed)
{
    for (; *allowed >= 0; allowed++)
        if (s == *allowed)
            return 1;
    return 0;
}

static const char *status_category(fmi3Status s)
{
    return s == fmi3OK ? "logAll" : s == fmi3Warning ? "logStatusWarning" : s == fmi3Discard ? "logStatusDiscard"
         : s == fmi3Error ? "logStatusError" : "logStatusFatal";
}

/* Deliver a message: Warning and worse always, OK ones with logging on and in a chosen category. */
static void emit(Inst *I, fmi3InstanceEnvironment env, fmi3LogMessageCallback logger, int logging_on,
                 fmi3Status status, const char *category, const char *msg)
{
    if (!logger)
        return;
    if (status < fmi3Warning) {
        if (!(I ? I->logging_on : logging_on))
            return;
        if (I && I->categories) {
            size_t k;
            for (k = 0; k < I->ncategories; k++)
                if (category && !strcmp(I->categories[k], category))
                    break;
            if (k == I->ncategories)
                return;
        }
    }
    logger(env, status, category ? category : status_category(status), msg);
}

static fmi3Status logf_(Inst *I, fmi3Status status, const char *fmt, ...)
{
    char msg[2048];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    emit(I, I->env, I->logger, I->logging_on, status, NULL, msg);
    return status;
}

/* ---- calls into the slave ------------------------------------------------------------------------ */

static fmi3Status drain(Inst *I)
{
    fmi3Status worst = fmi3OK;
    Py_ssize_t n = I->queue ? py.ListSize(I->queue) : 0;
    if (n <= 0) {
        if (n < 0)
            py.ErrClear();
        return fmi3OK;
    }
    PyObject *msgs = py.CallObjArgs(g_drain, I->queue, NULL);
    if (!msgs) {
        py.ErrClear();
        return fmi3OK;
    }
    Py_ssize_t m = py.ListSize(msgs);
    for (Py_ssize_t k = 0; k < m; k++) {
        PyObject *item = py.ListGetItem(msgs, k);
        long st = py.LongAsLong(py.TupleGetItem(item, 0));
        PyObject *cat = py.TupleGetItem(item, 1);
        const char *category = cat && cat != py.None ? py.UnicodeAsUTF8AndSize(cat, NULL) : NULL;
        const char *text = py.UnicodeAsUTF8AndSize(py.TupleGetItem(item, 2), NULL);
        if (st < fmi3OK || st > fmi3Fatal)
            st = fmi3Error;
        emit(I, I->env, I->logger, I->logging_on, (fmi3Status)st, category, text ? text : "");
        if (st > (long)worst)
            worst = (fmi3Status)st;
        py.ErrClear();
    }
    py.DecRef(msgs);
    return worst;
}

static fmi3Status python_failed(Inst *I, const char *call)
{
    char text[1536];
    exception_text(text, sizeof text);
    drain(I);
    I->state = S_ERROR;
    return logf_(I, fmi3Error, "%s: the slave raised %s", call, text);
}

static fmi3Status after_call(Inst *I, fmi3Status st)
{
    fmi3Status logged = drain(I);
    if (logged >= fmi3Error && st < fmi3Error) {
        st = fmi3Error;
        I->state = S_ERROR;
    }
    return st;
}

static PyObject *vr_tuple(Inst *I, int slot, const fmi3ValueReference *vr, size_t nvr)
{
    VrCache *c = &I->cache[slot];
    if (c->tuple && c->n == nvr && (nvr == 0 || !memcmp(c->vrs, vr, nvr * sizeof *vr)))
        return c->tuple;
    PyObject *t = py.TupleNew((Py_ssize_t)nvr);
    if (!t)
        return NULL;
    for (size_t k = 0; k < nvr; k++)
        py.TupleSetItem(t, (Py_ssize_t)k, py.LongFromLong((long)vr[k]));
    fmi3ValueReference *copy = malloc((nvr ? nvr : 1) * sizeof *vr);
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

static PyObject *value_list(Inst *I, int type, size_t n)
{
    PyObject *l = I->vals[type];
    if (l && py.ListSize(l) == (Py_ssize_t)n && *(Py_ssize_t *)l == 1)
        return l;
    if (l)
        py.DecRef(l);
    I->vals[type] = l = py.ListNew((Py_ssize_t)n);
    return l;
}

#define INST(c)                                                        \
    Inst *I = (Inst *)(c);                                             \
    if (!I || g_gone)                                                  \
        return fmi3Error;

static fmi3Status wrong_state(Inst *I, const char *call)
{
    return logf_(I, fmi3Error, "%s is not allowed in %s", call, STATE_NAME[I->state]);
}

/* The value references of a get or set; with every one scalar, nValues must equal their number. */
static fmi3Status check_vrs(Inst *I, const char *call, int type, const fmi3ValueReference *vr, size_t nvr,
                            size_t nvalues, int set)
{
    if (nvr && !vr)
        return logf_(I, fmi3Error, "%s: null value-reference array for %zu values", call, nvr);
    int scalar = 1;
    for (size_t k = 0; k < nvr && I->checked; k++) {
        fmi3ValueReference r = vr[k];
        if (r >= I->nvars || I->vtype[r] == T_NONE)
            return logf_(I, fmi3Error, "%s: value reference %u is not a variable of this FMU", call, r);
        if (I->vtype[r] != type)
            return logf_(I, fmi3Error, "%s: value reference %u (%s) is of type %s, not %s", call, r,
                         I->vname[r], TYPE_NAME[I->vtype[r]], TYPE_NAME[type]);
        scalar &= I->vscalar[r];
        if (set) {
            int how = I->vset[r];
            if (how == SET_NEVER)
                return logf_(I, fmi3Error, "%s: value reference %u (%s) cannot be set: only inputs and "
                             "parameters can", call, r, I->vname[r]);
            if (how == SET_BEFORE_INIT_END && !IN(S_INSTANTIATED, S_INIT))
                return logf_(I, fmi3Error, "%s: value reference %u (%s) can be set only before "
                             "fmi3ExitInitializationMode (state: %s)", call, r, I->vname[r], STATE_NAME[I->state]);
            if (how == SET_INSTANTIATED_ONLY && !IN(S_INSTANTIATED))
                return logf_(I, fmi3Error, "%s: value reference %u (%s) is a structural parameter: it can be set "
                             "only in Instantiated (state: %s)", call, r, I->vname[r], STATE_NAME[I->state]);
        }
    }
    if (I->checked && scalar && nvalues != nvr)
        return logf_(I, fmi3Error, "%s: %zu values for %zu scalar variables", call, nvalues, nvr);
    if (nvalues < nvr)
        return logf_(I, fmi3Error, "%s: %zu values for %zu value references", call, nvalues, nvr);
    return fmi3OK;
}

/* ---- instances ----------------------------------------------------------------------------------- */

const char *fmi3GetVersion(void) { return fmi3Version; }

static void clear_python(Inst *I)
{
    for (int k = 0; k < M_COUNT; k++)
        if (I->m[k])
            py.DecRef(I->m[k]), I->m[k] = NULL;
    for (int k = 0; k < 2 * T_COUNT; k++) {
        if (I->cache[k].tuple)
            py.DecRef(I->cache[k].tuple);
        I->cache[k].tuple = NULL;
    }
    for (int k = 0; k < T_COUNT; k++)
        if (I->vals[k])
            py.DecRef(I->vals[k]), I->vals[k] = NULL;
    if (I->strings)
        py.DecRef(I->strings), I->strings = NULL;
    if (I->queue)
        py.DecRef(I->queue), I->queue = NULL;
    if (I->slave)
        py.DecRef(I->slave), I->slave = NULL;
}

static void clear_table(Inst *I)
{
    for (int k = 0; k < 2 * T_COUNT; k++) {
        free(I->cache[k].vrs);
        I->cache[k].vrs = NULL;
        I->cache[k].n = 0;
    }
    for (size_t k = 0; k < I->nvars; k++)
        free(I->vname ? I->vname[k] : NULL);
    free(I->vname);
    free(I->vtype);
    free(I->vset);
    free(I->vscalar);
    I->vname = NULL, I->vtype = I->vset = I->vscalar = NULL, I->nvars = 0;
}

static void free_inst(Inst *I, int have_gil)
{
    if (!I)
        return;
    if (g_ready && !g_gone) {
        PyGILState_STATE gil = 0;
        if (!have_gil)
            gil = py.GILEnsure();
        clear_python(I);
        if (!have_gil)
            py.GILRelease(gil);
    }
    clear_table(I);
    for (size_t k = 0; k < I->ncategories; k++)
        free(I->categories[k]);
    free(I->categories);
    free(I->name);
    free(I->resources);
    free(I);
}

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
        logf_(I, fmi3Fatal, "fmi3InstantiateCoSimulation: cannot create the slave of %s: %s", I->resources, text);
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
    I->vscalar = calloc(nvars + 1, 1);
    I->vname = calloc(nvars + 1, sizeof(char *));
    for (Py_ssize_t k = 0; k < n && I->vtype && I->vset && I->vscalar && I->vname; k++) {
        PyObject *row = py.TupleGetItem(table, k);
        long vr = py.LongAsLong(py.TupleGetItem(row, 0));
        if (vr < 0)
            continue;
        I->vtype[vr] = (unsigned char)py.LongAsLong(py.TupleGetItem(row, 1));
        const char *caus = py.UnicodeAsUTF8AndSize(py.TupleGetItem(row, 2), NULL);
        const char *var = py.UnicodeAsUTF8AndSize(py.TupleGetItem(row, 3), NULL);
        const char *vname = py.UnicodeAsUTF8AndSize(py.TupleGetItem(row, 4), NULL);
        I->vscalar[vr] = py.IsTrue(py.TupleGetItem(row, 5)) > 0;
        free(I->vname[vr]);
        I->vname[vr] = dupstr(vname ? vname : "?");
        int how = SET_NEVER;
        if (var && strcmp(var, "constant") != 0 && caus) {
            if (!strcmp(caus, "input"))
                how = SET_ALWAYS;
            else if (!strcmp(caus, "parameter"))
                how = !strcmp(var, "tunable") ? SET_ALWAYS : SET_BEFORE_INIT_END;
            else if (!strcmp(caus, "structuralParameter"))
                how = !strcmp(var, "tunable") ? SET_ALWAYS : SET_INSTANTIATED_ONLY;
        }
        I->vset[vr] = (unsigned char)how;
    }
    py.DecRef(r);
    py.ErrClear();
    return 0;
}

static char *resource_dir(const char *path)
{
    char *out = dupstr(path);
    if (!out)
        return NULL;
    size_t n = strlen(out);
    while (n > 1 && out[n - 1] == '/')
        out[--n] = 0;
    return out;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)instantiationToken, (void)earlyReturnAllowed, (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables, (void)intermediateUpdate;
    if (eventModeUsed) {
        emit(NULL, instanceEnvironment, logMessage, 1, fmi3Fatal, NULL,
             "fmi3InstantiateCoSimulation: this FMU has no event mode (eventModeUsed must be false)");
        return NULL;
    }
    if (!resourcePath || !*resourcePath) {
        emit(NULL, instanceEnvironment, logMessage, 1, fmi3Fatal, NULL,
             "fmi3InstantiateCoSimulation: no resourcePath given (this FMU's Python code is in resources/)");
        return NULL;
    }
    char *resources = resource_dir(resourcePath);
    if (!resources)
        return NULL;
    char err[4096];
    int rc = 0;
    if (!__atomic_load_n(&g_ready, __ATOMIC_ACQUIRE)) {
        pthread_mutex_lock(&g_lock);
        rc = ensure_python(resources, BOOTSTRAP, err, sizeof err);
        pthread_mutex_unlock(&g_lock);
    }
    if (rc < 0) {
        emit(NULL, instanceEnvironment, logMessage, 1, fmi3Fatal, NULL, err);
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
    I->env = instanceEnvironment;
    I->logger = logMessage;
    I->logging_on = loggingOn != fmi3False;
    I->visible = visible != fmi3False;
    I->state = S_INSTANTIATED;
    PyGILState_STATE gil = py.GILEnsure();
    if (make_slave(I) < 0 || drain(I) >= fmi3Error) {
        free_inst(I, 1);
        py.GILRelease(gil);
        return NULL;
    }
    py.GILRelease(gil);
    return I;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    emit(NULL, instanceEnvironment, logMessage, 1, fmi3Fatal, NULL,
         "fmi3InstantiateModelExchange: this FMU supports co-simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    emit(NULL, instanceEnvironment, logMessage, 1, fmi3Fatal, NULL,
         "fmi3InstantiateScheduledExecution: this FMU supports co-simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c)
{
    free_inst((Inst *)c, 0);
}

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t nCategories, const fmi3String categories[])
{
    INST(c)
    for (size_t k = 0; k < I->ncategories; k++)
        free(I->categories[k]);
    free(I->categories);
    I->categories = NULL;
    I->ncategories = 0;
    I->logging_on = loggingOn != fmi3False;
    if (nCategories && categories) {
        I->categories = calloc(nCategories, sizeof(char *));
        for (size_t k = 0; I->categories && k < nCategories; k++)
            I->categories[I->ncategories++] = dupstr(categories[k]);
    }
    return fmi3OK;
}

static fmi3Status call_method(Inst *I, int m, const char *call, PyObject *a)
{
    PyObject *r = py.CallObjArgs(I->m[m], a, NULL);
    if (!r)
        return python_failed(I, call);
    py.DecRef(r);
    return after_call(I, fmi3OK);
}

static fmi3Status simple(fmi3Instance c, int m, const char *call, int from, int to)
{
    INST(c)
    if (I->state != from && !(m == M_TERMINATE && IN(S_INIT)))
        return wrong_state(I, call);
    PyGILState_STATE gil = py.GILEnsure();
    fmi3Status st = call_method(I, m, call, NULL);
    py.GILRelease(gil);
    if (st <= fmi3Warning)
        I->state = to;
    return st;
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    /* like pythonfmu3's library: the experiment's times are not passed to the slave */
    (void)toleranceDefined, (void)tolerance, (void)startTime, (void)stopTimeDefined, (void)stopTime;
    return simple(c, M_ENTER_INIT, "fmi3EnterInitializationMode", S_INSTANTIATED, S_INIT);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c)
{
    return simple(c, M_EXIT_INIT, "fmi3ExitInitializationMode", S_INIT, S_STEP);
}

fmi3Status fmi3Terminate(fmi3Instance c)
{
    return simple(c, M_TERMINATE, "fmi3Terminate", S_STEP, S_TERMINATED);
}

fmi3Status fmi3Reset(fmi3Instance c)
{
    INST(c)
    if (I->state == S_FATAL)
        return wrong_state(I, "fmi3Reset");
    PyGILState_STATE gil = py.GILEnsure();
    clear_python(I);
    clear_table(I);
    fmi3Status st;
    if (make_slave(I) < 0) {
        I->state = S_FATAL;
        st = fmi3Fatal;
    } else {
        st = after_call(I, fmi3OK);
        I->state = st <= fmi3Warning ? S_INSTANTIATED : S_ERROR;
    }
    py.GILRelease(gil);
    return st;
}

/* ---- values -------------------------------------------------------------------------------------- */

static const int SET_METHOD[T_COUNT] = {0, M_SET_F64, M_SET_I32, M_SET_I64, M_SET_U64, M_SET_BOOL, M_SET_STR, 0};
static const int GET_METHOD[T_COUNT] = {0, M_GET_F64, M_GET_I32, M_GET_I64, M_GET_U64, M_GET_BOOL, M_GET_STR, 0};

static fmi3Status set_values(fmi3Instance c, int type, const char *call, const fmi3ValueReference vr[], size_t nvr,
                             const void *values, size_t nvalues)
{
    INST(c)
    if (!IN(S_INSTANTIATED, S_INIT, S_STEP))
        return wrong_state(I, call);
    if (check_vrs(I, call, type, vr, nvr, nvalues, 1) != fmi3OK)
        return fmi3Error;
    if (nvr == 0)
        return fmi3OK;
    if (type == T_OTHER)
        return logf_(I, fmi3Error, "%s: this FMU has no variables of this type", call);
    if (nvalues && !values)
        return logf_(I, fmi3Error, "%s: null value array for %zu values", call, nvalues);
    PyGILState_STATE gil = py.GILEnsure();
    fmi3Status st;
    PyObject *vrs = vr_tuple(I, 2 * type, vr, nvr);
    PyObject *vals = vrs ? value_list(I, type, nvalues) : NULL;
    if (!vals) {
        st = python_failed(I, call);
        goto done;
    }
    for (size_t k = 0; k < nvalues; k++) {
        PyObject *v;
        switch (type) {
        case T_FLOAT64: v = py.FloatFromDouble(((const fmi3Float64 *)values)[k]); break;
        case T_INT32: v = py.LongFromLong(((const fmi3Int32 *)values)[k]); break;
        case T_INT64: v = py.LongFromLong((long)((const fmi3Int64 *)values)[k]); break;
        case T_UINT64: v = py.LongFromUnsignedLongLong(((const fmi3UInt64 *)values)[k]); break;
        case T_BOOLEAN: v = py.BoolFromLong(((const fmi3Boolean *)values)[k] != fmi3False); break;
        default: {
            const char *s = ((const fmi3String *)values)[k];
            v = py.UnicodeFromString(s ? s : "");
        }
        }
        if (!v) {
            st = python_failed(I, call);
            goto done;
        }
        py.ListSetItem(vals, (Py_ssize_t)k, v);
    }
    PyObject *r = py.CallObjArgs(I->m[SET_METHOD[type]], vrs, vals, NULL);
    if (!r) {
        st = python_failed(I, call);
        goto done;
    }
    py.DecRef(r);
    st = after_call(I, fmi3OK);
done:
    py.GILRelease(gil);
    return st;
}

static fmi3Status get_values(fmi3Instance c, int type, const char *call, const fmi3ValueReference vr[], size_t nvr,
                             void *values, size_t nvalues)
{
    INST(c)
    if (!IN(S_INIT, S_STEP, S_TERMINATED, S_ERROR))
        return wrong_state(I, call);
    if (check_vrs(I, call, type, vr, nvr, nvalues, 0) != fmi3OK)
        return fmi3Error;
    if (nvr == 0)
        return fmi3OK;
    if (type == T_OTHER)
        return logf_(I, fmi3Error, "%s: this FMU has no variables of this type", call);
    if (nvalues && !values)
        return logf_(I, fmi3Error, "%s: null value array for %zu values", call, nvalues);
    PyGILState_STATE gil = py.GILEnsure();
    fmi3Status st = fmi3OK;
    PyObject *vrs = vr_tuple(I, 2 * type + 1, vr, nvr);
    PyObject *r = vrs ? py.CallObjArgs(I->m[GET_METHOD[type]], vrs, NULL) : NULL;
    if (!r) {
        st = python_failed(I, call);
        goto done;
    }
    Py_ssize_t n = py.ListSize(r);
    if (n < 0) {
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
    if ((size_t)n != nvalues) {
        py.DecRef(r);
        drain(I);
        I->state = S_ERROR;
        st = logf_(I, fmi3Error, "%s: the slave returned %zd values, the host asked for %zu", call, n, nvalues);
        goto done;
    }
    if (type == T_STRING) {
        if (I->strings)
            py.DecRef(I->strings);
        I->strings = py.ListNew(0);
    }
    for (size_t k = 0; k < nvalues; k++) {
        PyObject *v = py.ListGetItem(r, (Py_ssize_t)k);
        switch (type) {
        case T_FLOAT64: ((fmi3Float64 *)values)[k] = py.FloatAsDouble(v); break;
        case T_INT32: ((fmi3Int32 *)values)[k] = (fmi3Int32)py.LongAsLong(v); break;
        case T_INT64: ((fmi3Int64 *)values)[k] = (fmi3Int64)py.LongAsLong(v); break;
        case T_UINT64: ((fmi3UInt64 *)values)[k] = (fmi3UInt64)py.LongAsUnsignedLongLong(v); break;
        case T_BOOLEAN: ((fmi3Boolean *)values)[k] = py.IsTrue(v) > 0 ? fmi3True : fmi3False; break;
        default: {
            const char *s = py.UnicodeAsUTF8AndSize(v, NULL);
            if (s && I->strings)
                py.ListAppend(I->strings, v);
            ((fmi3String *)values)[k] = s ? s : "";
        }
        }
        if (py.ErrOccurred()) {
            py.DecRef(r);
            st = python_failed(I, call);
            goto done;
        }
    }
    py.DecRef(r);
    st = after_call(I, fmi3OK);
done:
    py.GILRelease(gil);
    return st;
}

#define GETSET(Type, ctype, code)                                                                          \
    fmi3Status fmi3Get##Type(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, ctype values[],   \
                             size_t nValues)                                                              \
    {                                                                                                     \
        return get_values(c, code, "fmi3Get" #Type, vr, nvr, values, nValues);                           \
    }                                                                                                     \
    fmi3Status fmi3Set##Type(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const ctype values[], \
                             size_t nValues)                                                              \
    {                                                                                                     \
        return set_values(c, code, "fmi3Set" #Type, vr, nvr, values, nValues);                            \
    }

GETSET(Float64, fmi3Float64, T_FLOAT64)
GETSET(Int32, fmi3Int32, T_INT32)
GETSET(Int64, fmi3Int64, T_INT64)
GETSET(UInt64, fmi3UInt64, T_UINT64)
GETSET(Boolean, fmi3Boolean, T_BOOLEAN)
GETSET(String, fmi3String, T_STRING)
GETSET(Float32, fmi3Float32, T_OTHER)
GETSET(Int8, fmi3Int8, T_OTHER)
GETSET(UInt8, fmi3UInt8, T_OTHER)
GETSET(Int16, fmi3Int16, T_OTHER)
GETSET(UInt16, fmi3UInt16, T_OTHER)
GETSET(UInt32, fmi3UInt32, T_OTHER)

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues)
{
    (void)valueSizes;
    return get_values(c, T_OTHER, "fmi3GetBinary", vr, nvr, values, nValues);
}

fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    (void)valueSizes;
    return set_values(c, T_OTHER, "fmi3SetBinary", vr, nvr, values, nValues);
}

fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[])
{
    return get_values(c, T_OTHER, "fmi3GetClock", vr, nvr, values, nvr);
}

fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[])
{
    return set_values(c, T_OTHER, "fmi3SetClock", vr, nvr, values, nvr);
}

/* ---- stepping ------------------------------------------------------------------------------------ */

/* An attribute of the slave's step result, as a truth value (absent: -1). */
static int flag(PyObject *r, const char *name)
{
    PyObject *a = py.GetAttrString(r, name);
    if (!a) {
        py.ErrClear();
        return -1;
    }
    int v = py.IsTrue(a) > 0;
    py.DecRef(a);
    return v;
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    INST(c)
    if (eventHandlingNeeded)
        *eventHandlingNeeded = fmi3False;
    if (terminateSimulation)
        *terminateSimulation = fmi3False;
    if (earlyReturn)
        *earlyReturn = fmi3False;
    if (lastSuccessfulTime)
        *lastSuccessfulTime = currentCommunicationPoint;
    if (I->state != S_STEP)
        return wrong_state(I, "fmi3DoStep");
    PyGILState_STATE gil = py.GILEnsure();
    fmi3Status st = fmi3OK;
    PyObject *t = py.FloatFromDouble(currentCommunicationPoint);
    PyObject *h = py.FloatFromDouble(communicationStepSize);
    PyObject *r = t && h ? py.CallObjArgs(I->m[M_DO_STEP], t, h, NULL) : NULL;
    if (t)
        py.DecRef(t);
    if (h)
        py.DecRef(h);
    if (!r) {
        st = python_failed(I, "fmi3DoStep");
        goto done;
    }
    if (r != py.True) {
        /* a Fmi3StepResult (status and flags) or a truth value (false: Discard) */
        PyObject *s = py.GetAttrString(r, "status");
        if (s) {
            long v = py.LongAsLong(s);
            py.DecRef(s);
            st = v >= fmi3OK && v <= fmi3Fatal ? (fmi3Status)v : fmi3Error;
            int f;
            if ((f = flag(r, "eventHandlingNeeded")) > 0 && eventHandlingNeeded)
                *eventHandlingNeeded = fmi3True;
            if ((f = flag(r, "terminateSimulation")) > 0 && terminateSimulation)
                *terminateSimulation = fmi3True;
            if ((f = flag(r, "earlyReturn")) > 0 && earlyReturn)
                *earlyReturn = fmi3True;
        } else {
            py.ErrClear();
            int ok = py.IsTrue(r);
            if (ok < 0) {
                py.DecRef(r);
                st = python_failed(I, "fmi3DoStep");
                goto done;
            }
            st = ok ? fmi3OK : fmi3Discard;
        }
        py.ErrClear();
    }
    py.DecRef(r);
    if (st <= fmi3Warning && lastSuccessfulTime)
        *lastSuccessfulTime = currentCommunicationPoint + communicationStepSize;
    if (st == fmi3Discard) {
        drain(I);  /* the slave declined the step (the face: with the reason logged) */
    } else {
        st = after_call(I, st);
        if (st >= fmi3Error)
            I->state = st == fmi3Fatal ? S_FATAL : S_ERROR;
    }
done:
    py.GILRelease(gil);
    return st;
}

/* ---- FMU state -------------------------------------------------------------------------------- */

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *state)
{
    INST(c)
    if (I->state == S_FATAL)
        return wrong_state(I, "fmi3GetFMUState");
    if (!state)
        return logf_(I, fmi3Error, "fmi3GetFMUState: null state pointer");
    PyGILState_STATE gil = py.GILEnsure();
    fmi3Status st;
    PyObject *r = py.CallObjArgs(I->m[M_GET_STATE], NULL);
    if (!r) {
        st = python_failed(I, "fmi3GetFMUState");
    } else {
        if (*state)
            py.DecRef((PyObject *)*state);
        *state = (fmi3FMUState)r;
        st = after_call(I, fmi3OK);
    }
    py.GILRelease(gil);
    return st;
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state)
{
    INST(c)
    if (I->state == S_FATAL)
        return wrong_state(I, "fmi3SetFMUState");
    if (!state)
        return logf_(I, fmi3Error, "fmi3SetFMUState: null state");
    PyGILState_STATE gil = py.GILEnsure();
    fmi3Status st = call_method(I, M_SET_STATE, "fmi3SetFMUState", (PyObject *)state);
    py.GILRelease(gil);
    return st;
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *state)
{
    INST(c)
    if (state && *state) {
        PyGILState_STATE gil = py.GILEnsure();
        py.DecRef((PyObject *)*state);
        py.GILRelease(gil);
        *state = NULL;
    }
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState state, size_t *size)
{
    INST(c)
    if (!state || !size)
        return logf_(I, fmi3Error, "fmi3SerializedFMUStateSize: null state or size");
    PyGILState_STATE gil = py.GILEnsure();
    fmi3Status st;
    PyObject *b = py.CallObjArgs(g_to_bytes, I->slave, (PyObject *)state, NULL);
    if (!b) {
        st = python_failed(I, "fmi3SerializedFMUStateSize");
    } else {
        *size = (size_t)py.BytesSize(b);
        py.DecRef(b);
        st = after_call(I, fmi3OK);
    }
    py.GILRelease(gil);
    return st;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState state, fmi3Byte serializedState[], size_t size)
{
    INST(c)
    if (!state || (size && !serializedState))
        return logf_(I, fmi3Error, "fmi3SerializeFMUState: null state or buffer");
    PyGILState_STATE gil = py.GILEnsure();
    fmi3Status st;
    PyObject *b = py.CallObjArgs(g_to_bytes, I->slave, (PyObject *)state, NULL);
    if (!b) {
        st = python_failed(I, "fmi3SerializeFMUState");
    } else {
        size_t n = (size_t)py.BytesSize(b);
        if (n > size) {
            st = logf_(I, fmi3Error, "fmi3SerializeFMUState: the state needs %zu bytes, the buffer has %zu", n, size);
        } else {
            memcpy(serializedState, py.BytesAsString(b), n);
            st = after_call(I, fmi3OK);
        }
        py.DecRef(b);
    }
    py.GILRelease(gil);
    return st;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte serializedState[], size_t size, fmi3FMUState *state)
{
    INST(c)
    if (!state || (size && !serializedState))
        return logf_(I, fmi3Error, "fmi3DeserializeFMUState: null state pointer or data");
    PyGILState_STATE gil = py.GILEnsure();
    fmi3Status st;
    PyObject *b = py.BytesFromStringAndSize((const char *)serializedState, (Py_ssize_t)size);
    PyObject *r = b ? py.CallObjArgs(g_from_bytes, I->slave, b, NULL) : NULL;
    if (b)
        py.DecRef(b);
    if (!r) {
        st = python_failed(I, "fmi3DeserializeFMUState");
    } else {
        *state = (fmi3FMUState)r;
        st = after_call(I, fmi3OK);
    }
    py.GILRelease(gil);
    return st;
}

/* ---- not supported ------------------------------------------------------------------------------ */

#define UNSUPPORTED(call, why)                                                   \
    {                                                                            \
        INST(c)                                                                  \
        return logf_(I, fmi3Error, "%s is not supported by this FMU (%s)", call, why); \
    }
#define CS_ONLY "it is a co-simulation FMU without event mode"

fmi3Status fmi3EnterEventMode(fmi3Instance c) UNSUPPORTED("fmi3EnterEventMode", CS_ONLY)
fmi3Status fmi3EnterStepMode(fmi3Instance c) UNSUPPORTED("fmi3EnterStepMode", CS_ONLY)
fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) UNSUPPORTED("fmi3EnterConfigurationMode", "no structural parameters")
fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) UNSUPPORTED("fmi3ExitConfigurationMode", "no structural parameters")
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) UNSUPPORTED("fmi3EvaluateDiscreteStates", CS_ONLY)
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) UNSUPPORTED("fmi3EnterContinuousTimeMode", "co-simulation only")

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference valueReference, size_t *nDependencies)
{
    (void)valueReference, (void)nDependencies;
    UNSUPPORTED("fmi3GetNumberOfVariableDependencies", "the dependencies are in the model description")
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent, size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[], size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t nDependencies)
{
    (void)dependent, (void)elementIndicesOfDependent, (void)independents, (void)elementIndicesOfIndependents;
    (void)dependencyKinds, (void)nDependencies;
    UNSUPPORTED("fmi3GetVariableDependencies", "the dependencies are in the model description")
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity;
    (void)nSensitivity;
    UNSUPPORTED("fmi3GetDirectionalDerivative", "providesDirectionalDerivatives is false")
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity;
    (void)nSensitivity;
    UNSUPPORTED("fmi3GetAdjointDerivative", "providesAdjointDerivatives is false")
}

#define CLOCKS "it has no clocks"
fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    (void)vr, (void)nvr, (void)intervals, (void)qualifiers;
    UNSUPPORTED("fmi3GetIntervalDecimal", CLOCKS)
}
fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
{
    (void)vr, (void)nvr, (void)counters, (void)resolutions, (void)qualifiers;
    UNSUPPORTED("fmi3GetIntervalFraction", CLOCKS)
}
fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 shifts[])
{
    (void)vr, (void)nvr, (void)shifts;
    UNSUPPORTED("fmi3GetShiftDecimal", CLOCKS)
}
fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[])
{
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    UNSUPPORTED("fmi3GetShiftFraction", CLOCKS)
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                  const fmi3Float64 intervals[])
{
    (void)vr, (void)nvr, (void)intervals;
    UNSUPPORTED("fmi3SetIntervalDecimal", CLOCKS)
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    UNSUPPORTED("fmi3SetIntervalFraction", CLOCKS)
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 shifts[])
{
    (void)vr, (void)nvr, (void)shifts;
    UNSUPPORTED("fmi3SetShiftDecimal", CLOCKS)
}
fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    UNSUPPORTED("fmi3SetShiftFraction", CLOCKS)
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
    (void)discreteStatesNeedUpdate, (void)terminateSimulation, (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged, (void)nextEventTimeDefined, (void)nextEventTime;
    UNSUPPORTED("fmi3UpdateDiscreteStates", CS_ONLY)
}

#define ME_ONLY "it is a co-simulation FMU"
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    UNSUPPORTED("fmi3CompletedIntegratorStep", ME_ONLY)
}
fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time)
{
    (void)time;
    UNSUPPORTED("fmi3SetTime", ME_ONLY)
}
fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 continuousStates[], size_t nContinuousStates)
{
    (void)continuousStates, (void)nContinuousStates;
    UNSUPPORTED("fmi3SetContinuousStates", ME_ONLY)
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 derivatives[], size_t nContinuousStates)
{
    (void)derivatives, (void)nContinuousStates;
    UNSUPPORTED("fmi3GetContinuousStateDerivatives", ME_ONLY)
}
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 eventIndicators[], size_t nEventIndicators)
{
    (void)eventIndicators, (void)nEventIndicators;
    UNSUPPORTED("fmi3GetEventIndicators", ME_ONLY)
}
fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 continuousStates[], size_t nContinuousStates)
{
    (void)continuousStates, (void)nContinuousStates;
    UNSUPPORTED("fmi3GetContinuousStates", ME_ONLY)
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 nominals[], size_t nContinuousStates)
{
    (void)nominals, (void)nContinuousStates;
    UNSUPPORTED("fmi3GetNominalsOfContinuousStates", ME_ONLY)
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *nEventIndicators)
{
    (void)nEventIndicators;
    UNSUPPORTED("fmi3GetNumberOfEventIndicators", ME_ONLY)
}
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *nContinuousStates)
{
    (void)nContinuousStates;
    UNSUPPORTED("fmi3GetNumberOfContinuousStates", ME_ONLY)
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues)
{
    (void)vr, (void)nvr, (void)orders, (void)values, (void)nValues;
    UNSUPPORTED("fmi3GetOutputDerivatives", "maxOutputDerivativeOrder is 0")
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clockReference, fmi3Float64 activationTime)
{
    (void)clockReference, (void)activationTime;
    UNSUPPORTED("fmi3ActivateModelPartition", "co-simulation only")
}
