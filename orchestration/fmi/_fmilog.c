/* The master's FMI logger in C: FMU log messages counted and kept in a bounded ring, not in Python.
 *
 * An FMU instantiated with logging on may log at every call (many Modelica and Simulink exports
 * do). Through a Python callback each message costs a few microseconds and, kept in a list, grows
 * the process by ~0.5 kB per step. Here one Sink per instance receives the messages in C:
 *
 *   - FMI 2.0: `logger2`, the variadic fmi2CallbackLogger, formats with vsnprintf; the sink's own
 *     fmi2CallbackFunctions struct (Sink.callbacks) carries it, with the sink as
 *     componentEnvironment, so each message is attributed to its instance without a name lookup;
 *   - FMI 3.0: `logger3`, fmi3LogMessageCallback (already formatted), the sink as instanceEnvironment;
 *   - any other path (FMI 1.0 through FMPy's proxy, an FMI 3 model exchange FMU through FMPy):
 *     Sink.add(status, category, message) from Python, the same bookkeeping.
 *
 * Each message is counted by status; the last `capacity` messages (default 100) are kept in a
 * ring, each cut to RING_TEXT bytes; the last one of status >= Discard (the master's "error":
 * it fails the run) is kept whole, up to MSG_MAX bytes, for the run's error message. Only a
 * message of status >= `threshold` calls into Python (`forward(status, category, message)`,
 * the GIL taken for it): Warning and above by default, everything for `--log debug`. An OK
 * message of a chatty FMU therefore costs one vsnprintf and a copy, never a Python object, and
 * memory stays the same whatever the length of the run.
 *
 * `errors` (Sink.errors_address) is the count of status >= Discard messages, which the C tick loop
 * (_fmiplan.c) reads after every call as the Python loop reads Sink.error_count.
 *
 * A message that arrives without a componentEnvironment (an FMU that drops it) is attributed by
 * its instance name to a live sink, with the GIL held for the look-up.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include "structmember.h"
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define RING_DEFAULT 100
#define RING_TEXT 512           /* bytes of a message kept in the ring (cut with "...") */
#define CATEGORY_TEXT 64
#define MSG_MAX (64 * 1024)     /* the longest message formatted whole */
#define N_STATUS 6              /* OK, Warning, Discard, Error, Fatal, Pending; others count as "other" */

typedef struct {
    int status;
    char category[CATEGORY_TEXT];
    char text[RING_TEXT];
} Entry;

/* fmi2CallbackFunctions (fmi2FunctionTypes.h), laid out without the headers */
typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, int);
    void *componentEnvironment;
} Callbacks2;

typedef struct Sink {
    PyObject_HEAD
    long errors;                    /* messages of status >= 2 (Discard and worse) */
    long counts[N_STATUS + 1];      /* by status; [N_STATUS]: any other value */
    Py_ssize_t capacity, head, size;
    Entry *ring;
    int threshold;                  /* forward messages of this status and above to Python */
    PyObject *forward;              /* callable(status, category, message) or None */
    PyObject *name;                 /* the instance name (str) */
    char *cname;                    /* the same, UTF-8, for a look-up by name */
    char *last_error;               /* the last message of status >= 2, whole */
    Callbacks2 callbacks;           /* the FMI 2 callbacks of this instance */
    struct Sink *prev, *next;       /* the live sinks, for a message without its environment */
} Sink;

static Sink *live = NULL;           /* changed with the GIL held only */

static void logger2(void *env, const char *instance, int status, const char *category, const char *message, ...);

/* one message into the sink: counted, kept in the ring, the last error kept whole, forwarded */
static void record(Sink *s, int status, const char *category, const char *text, int have_gil)
{
    int i = status >= 0 && status < N_STATUS ? status : N_STATUS;
    Entry *e;
    size_t len;
    s->counts[i]++;
    if (category == NULL)
        category = "";
    if (text == NULL)
        text = "";
    if (s->capacity > 0) {
        e = &s->ring[s->head];
        s->head = (s->head + 1) % s->capacity;
        if (s->size < s->capacity)
            s->size++;
        e->status = status;
        len = strlen(category);     /* copied, not printed: printf is slow in a process whose
                                       libraries register printf hooks (numpy's libquadmath) */
        if (len >= CATEGORY_TEXT)
            len = CATEGORY_TEXT - 1;
        memcpy(e->category, category, len);
        e->category[len] = '\0';
        len = strlen(text);
        if (len < RING_TEXT) {
            memcpy(e->text, text, len + 1);
        } else {
            memcpy(e->text, text, RING_TEXT - 4);
            memcpy(e->text + RING_TEXT - 4, "...", 4);
        }
    }
    if (status >= 2) {
        size_t n = strlen(text);
        char *copy = (char *)malloc(n + 1);
        if (copy != NULL) {
            memcpy(copy, text, n + 1);
            free(s->last_error);
            s->last_error = copy;
        }
        s->errors++;
    }
    if (status >= s->threshold && s->forward != NULL && s->forward != Py_None) {
#if PY_VERSION_HEX >= 0x030D0000
        if (Py_IsFinalizing())
            return;
#else
        if (_Py_IsFinalizing())
            return;
#endif
        PyGILState_STATE g = PyGILState_UNLOCKED;
        if (!have_gil)
            g = PyGILState_Ensure();
        /* an exception the FMU's own Python left set (PythonFMU) must survive this call: the
         * tick loop reads it after the FMI call returns */
        PyObject *et, *ev, *tb;
        PyErr_Fetch(&et, &ev, &tb);
        PyObject *cat = PyUnicode_DecodeUTF8(category, (Py_ssize_t)strlen(category), "replace");
        PyObject *msg = PyUnicode_DecodeUTF8(text, (Py_ssize_t)strlen(text), "replace");
        PyObject *r = NULL;
        if (cat != NULL && msg != NULL)
            r = PyObject_CallFunction(s->forward, "iOO", status, cat, msg);
        if (r == NULL)
            PyErr_WriteUnraisable(s->forward);
        Py_XDECREF(r);
        Py_XDECREF(cat);
        Py_XDECREF(msg);
        PyErr_Restore(et, ev, tb);
        if (!have_gil)
            PyGILState_Release(g);
    }
}

/* a sink by instance name (GIL held) */
static Sink *by_name(const char *instance)
{
    for (Sink *s = live; s != NULL && instance != NULL; s = s->next)
        if (s->cname != NULL && strcmp(s->cname, instance) == 0)
            return s;
    return NULL;
}

/* format `message` with its arguments into buf, or into a malloc'd buffer (*big) when longer; a
 * message without a conversion, or "%s" alone (how many FMUs pass a text they formatted), is
 * taken as it is, as vsnprintf would give it */
static const char *format(char *buf, size_t size, char **big, const char *message, va_list ap)
{
    va_list again;
    *big = NULL;
    if (strchr(message, '%') == NULL)
        return message;
    if (message[0] == '%' && message[1] == 's' && message[2] == '\0') {
        const char *arg = va_arg(ap, const char *);
        return arg != NULL ? arg : "(null)";
    }
    va_copy(again, ap);
    int n = vsnprintf(buf, size, message, ap);
    if (n >= (int)size) {
        size_t want = (size_t)n + 1 < MSG_MAX ? (size_t)n + 1 : MSG_MAX;
        *big = (char *)malloc(want);
        if (*big != NULL)
            vsnprintf(*big, want, message, again);
    }
    va_end(again);
    if (n < 0)
        return message;             /* a bad format: the message as it came */
    return *big != NULL ? *big : buf;
}

/* fmi2CallbackLogger: `env` is the sink this module gave the instance as componentEnvironment */
static void logger2(void *env, const char *instance, int status, const char *category, const char *message, ...)
{
    char buf[1024], *big;
    va_list ap;
    Sink *s = (Sink *)env;
    int have_gil = 0;
    PyGILState_STATE g = PyGILState_UNLOCKED;
    if (message == NULL)
        message = "";
    va_start(ap, message);
    const char *text = format(buf, sizeof buf, &big, message, ap);
    va_end(ap);
    if (s == NULL) {                /* no environment: look the instance up by name, with the GIL */
        g = PyGILState_Ensure();
        have_gil = 1;
        s = by_name(instance);
    }
    if (s != NULL)
        record(s, status, category, text, have_gil);
    if (have_gil)
        PyGILState_Release(g);
    free(big);
}

/* fmi3LogMessageCallback: the message arrives formatted */
static void logger3(void *env, int status, const char *category, const char *message)
{
    if (env != NULL)
        record((Sink *)env, status, category, message, 0);
}

/* -- the Python type ------------------------------------------------------------------------- */

static int sink_init(Sink *s, PyObject *args, PyObject *kw)
{
    static char *names[] = {"name", "threshold", "forward", "capacity", NULL};
    PyObject *name, *forward = Py_None;
    int threshold = 1;
    Py_ssize_t capacity = RING_DEFAULT;
    if (s->ring != NULL) {
        PyErr_SetString(PyExc_TypeError, "Sink: already initialised");
        return -1;
    }
    if (!PyArg_ParseTupleAndKeywords(args, kw, "U|iOn", names, &name, &threshold, &forward, &capacity))
        return -1;
    if (capacity < 0 || capacity > 1000000) {
        PyErr_Format(PyExc_ValueError, "Sink: expected a capacity of 0 to 1000000 messages, got %zd", capacity);
        return -1;
    }
    if (forward != Py_None && !PyCallable_Check(forward)) {
        PyErr_SetString(PyExc_TypeError, "Sink: expected forward to be callable or None");
        return -1;
    }
    const char *utf8 = PyUnicode_AsUTF8(name);
    if (utf8 == NULL)
        return -1;
    s->ring = (Entry *)PyMem_Calloc(capacity ? (size_t)capacity : 1, sizeof(Entry));
    s->cname = (char *)PyMem_Malloc(strlen(utf8) + 1);
    if (s->ring == NULL || s->cname == NULL) {
        PyErr_NoMemory();
        return -1;
    }
    strcpy(s->cname, utf8);
    s->capacity = capacity;
    s->threshold = threshold;
    Py_INCREF(name);
    s->name = name;
    Py_INCREF(forward);
    s->forward = forward;
    s->callbacks.logger = logger2;
    s->callbacks.allocateMemory = calloc;
    s->callbacks.freeMemory = free;
    s->callbacks.stepFinished = NULL;
    s->callbacks.componentEnvironment = s;
    s->next = live;
    if (live != NULL)
        live->prev = s;
    live = s;
    return 0;
}

static void sink_dealloc(Sink *s)
{
    if (s->ring != NULL) {          /* initialised: in the list of live sinks */
        if (s->prev != NULL)
            s->prev->next = s->next;
        else if (live == s)
            live = s->next;
        if (s->next != NULL)
            s->next->prev = s->prev;
    }
    PyMem_Free(s->ring);
    PyMem_Free(s->cname);
    free(s->last_error);
    Py_XDECREF(s->name);
    Py_XDECREF(s->forward);
    Py_TYPE(s)->tp_free((PyObject *)s);
}

/* Sink.add(status, category, message): a message delivered by Python (str or bytes, or None) */
static PyObject *sink_add(Sink *s, PyObject *args)
{
    int status;
    PyObject *cat_o, *msg_o;
    if (!PyArg_ParseTuple(args, "iOO", &status, &cat_o, &msg_o))
        return NULL;
    PyObject *objs[2] = {cat_o, msg_o};
    const char *text[2];
    for (int i = 0; i < 2; i++) {
        if (objs[i] == Py_None) {
            text[i] = "";
        } else if (PyBytes_Check(objs[i])) {
            text[i] = PyBytes_AS_STRING(objs[i]);
        } else if (PyUnicode_Check(objs[i])) {
            text[i] = PyUnicode_AsUTF8(objs[i]);
            if (text[i] == NULL)
                return NULL;
        } else {
            PyErr_SetString(PyExc_TypeError, "Sink.add: expected the category and message as str, bytes or None");
            return NULL;
        }
    }
    record(s, status, text[0], text[1], 1);
    Py_RETURN_NONE;
}

/* Sink.messages() -> [(status, category, message)], oldest first (at most `capacity`) */
static PyObject *sink_messages(Sink *s, PyObject *unused)
{
    PyObject *out = PyList_New(s->size);
    if (out == NULL)
        return NULL;
    for (Py_ssize_t j = 0; j < s->size; j++) {
        Entry *e = &s->ring[(s->head - s->size + j + s->capacity) % s->capacity];
        PyObject *item = Py_BuildValue("(iNN)", e->status,
                                       PyUnicode_DecodeUTF8(e->category, (Py_ssize_t)strlen(e->category), "replace"),
                                       PyUnicode_DecodeUTF8(e->text, (Py_ssize_t)strlen(e->text), "replace"));
        if (item == NULL) {
            Py_DECREF(out);
            return NULL;
        }
        PyList_SET_ITEM(out, j, item);
    }
    return out;
}

/* Sink.counts() -> (OK, Warning, Discard, Error, Fatal, Pending, other) */
static PyObject *sink_counts(Sink *s, PyObject *unused)
{
    PyObject *out = PyTuple_New(N_STATUS + 1);
    if (out == NULL)
        return NULL;
    for (int i = 0; i <= N_STATUS; i++)
        PyTuple_SET_ITEM(out, i, PyLong_FromLong(s->counts[i]));
    return out;
}

static PyObject *sink_last_error(Sink *s, PyObject *unused)
{
    const char *t = s->last_error ? s->last_error : "";
    return PyUnicode_DecodeUTF8(t, (Py_ssize_t)strlen(t), "replace");
}

static PyObject *get_errors_address(Sink *s, void *c) { return PyLong_FromVoidPtr(&s->errors); }
static PyObject *get_callbacks_address(Sink *s, void *c) { return PyLong_FromVoidPtr(&s->callbacks); }
static PyObject *get_environment(Sink *s, void *c) { return PyLong_FromVoidPtr(s); }

static PyMemberDef sink_members[] = {
    {"error_count", T_LONG, offsetof(Sink, errors), READONLY, "messages of status Discard and worse"},
    {"name", T_OBJECT, offsetof(Sink, name), READONLY, "the instance name"},
    {"capacity", T_PYSSIZET, offsetof(Sink, capacity), READONLY, "messages the ring keeps"},
    {"threshold", T_INT, offsetof(Sink, threshold), READONLY, "the lowest status forwarded to Python"},
    {NULL},
};

static PyGetSetDef sink_getset[] = {
    {"errors_address", (getter)get_errors_address, NULL, "address of the error count (a C long)", NULL},
    {"callbacks_address", (getter)get_callbacks_address, NULL, "address of this sink's fmi2CallbackFunctions", NULL},
    {"environment", (getter)get_environment, NULL, "the instanceEnvironment an FMI 3 instance is given", NULL},
    {NULL},
};

static PyMethodDef sink_methods[] = {
    {"add", (PyCFunction)sink_add, METH_VARARGS, "add(status, category, message): one message from Python."},
    {"messages", (PyCFunction)sink_messages, METH_NOARGS, "messages() -> [(status, category, message)], oldest first."},
    {"counts", (PyCFunction)sink_counts, METH_NOARGS, "counts() -> messages by status (OK .. Pending, other)."},
    {"last_error", (PyCFunction)sink_last_error, METH_NOARGS, "last_error() -> the last message of status >= Discard."},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject SinkType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "orchestration.fmi._fmilog.Sink",
    .tp_basicsize = sizeof(Sink),
    .tp_dealloc = (destructor)sink_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Sink(name, threshold=1, forward=None, capacity=100): one FMU instance's log messages.",
    .tp_methods = sink_methods,
    .tp_members = sink_members,
    .tp_getset = sink_getset,
    .tp_init = (initproc)sink_init,
    .tp_new = PyType_GenericNew,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_fmilog", "FMU log messages received in C, counted and kept bounded (optional).",
    -1, NULL, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__fmilog(void)
{
    if (PyType_Ready(&SinkType) < 0)
        return NULL;
    PyObject *m = PyModule_Create(&module);
    if (m == NULL)
        return NULL;
    Py_INCREF(&SinkType);
    if (PyModule_AddObject(m, "Sink", (PyObject *)&SinkType) < 0
        || PyModule_AddObject(m, "logger2_address", PyLong_FromVoidPtr((void *)logger2)) < 0
        || PyModule_AddObject(m, "logger3_address", PyLong_FromVoidPtr((void *)logger3)) < 0
        || PyModule_AddIntConstant(m, "RING_DEFAULT", RING_DEFAULT) < 0
        || PyModule_AddIntConstant(m, "RING_TEXT", RING_TEXT) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
