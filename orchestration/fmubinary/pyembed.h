/* marine-fmu export libraries: the part FMI 2.0 (fmi2_export.c) and FMI 3.0 (fmi3_export.c) share.
 *
 * Finding a Python when the host runs none, loading its libpython with RTLD_GLOBAL, resolving every
 * CPython function used with dlsym, starting the interpreter (or using the host's), running the
 * library's Python half (a bootstrap defining make, drain, describe, to_bytes and from_bytes) and
 * finalising at exit an interpreter this library started. Included once by each library (the
 * functions are static: every library is one compilation unit). See the comment at the top of
 * fmi2_export.c for the order in which a Python is looked for.
 */
#ifndef MARINE_FMU_PYEMBED_H
#define MARINE_FMU_PYEMBED_H

#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <pthread.h>
#include <spawn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>
#include <wchar.h>

extern char **environ;

/* ---- the CPython functions used, resolved at run time ------------------------------------------ */

typedef struct _object PyObject;
typedef ssize_t Py_ssize_t;
typedef int PyGILState_STATE;

static struct {
    int (*IsInitialized)(void);
    void (*InitializeEx)(int);
    int (*FinalizeEx)(void);
    void (*SetProgramName)(const wchar_t *);
    wchar_t *(*DecodeLocale)(const char *, size_t *);
    const char *(*GetVersion)(void);
    void *(*EvalSaveThread)(void);
    PyGILState_STATE (*GILEnsure)(void);
    void (*GILRelease)(PyGILState_STATE);
    void (*IncRef)(PyObject *);
    void (*DecRef)(PyObject *);
    PyObject *(*ListNew)(Py_ssize_t);
    int (*ListSetItem)(PyObject *, Py_ssize_t, PyObject *);
    PyObject *(*ListGetItem)(PyObject *, Py_ssize_t);
    Py_ssize_t (*ListSize)(PyObject *);
    int (*ListAppend)(PyObject *, PyObject *);
    PyObject *(*TupleNew)(Py_ssize_t);
    int (*TupleSetItem)(PyObject *, Py_ssize_t, PyObject *);
    PyObject *(*TupleGetItem)(PyObject *, Py_ssize_t);
    Py_ssize_t (*TupleSize)(PyObject *);
    PyObject *(*FloatFromDouble)(double);
    double (*FloatAsDouble)(PyObject *);
    PyObject *(*LongFromLong)(long);
    long (*LongAsLong)(PyObject *);
    PyObject *(*LongFromUnsignedLongLong)(unsigned long long);
    unsigned long long (*LongAsUnsignedLongLong)(PyObject *);
    PyObject *(*BoolFromLong)(long);
    int (*IsTrue)(PyObject *);
    PyObject *(*CallObjArgs)(PyObject *, ...);
    PyObject *(*GetAttrString)(PyObject *, const char *);
    PyObject *(*UnicodeFromString)(const char *);
    PyObject *(*UnicodeDecodeFSDefault)(const char *);
    const char *(*UnicodeAsUTF8AndSize)(PyObject *, Py_ssize_t *);
    PyObject *(*BytesFromStringAndSize)(const char *, Py_ssize_t);
    char *(*BytesAsString)(PyObject *);
    Py_ssize_t (*BytesSize)(PyObject *);
    PyObject *(*ErrOccurred)(void);
    void (*ErrFetch)(PyObject **, PyObject **, PyObject **);
    void (*ErrClear)(void);
    void (*ErrNormalize)(PyObject **, PyObject **, PyObject **);
    PyObject *(*DictNew)(void);
    PyObject *(*DictGetItemString)(PyObject *, const char *);
    int (*DictSetItemString)(PyObject *, const char *, PyObject *);
    PyObject *(*ImportModule)(const char *);
    PyObject *(*SequenceList)(PyObject *);
    PyObject *(*RunStringFlags)(const char *, int, PyObject *, PyObject *, void *);
    int (*SysSetObject)(const char *, PyObject *);
    PyObject *None;
    PyObject *True;
} py;

#define PY_FILE_INPUT 257

/* ---- process-wide state ------------------------------------------------------------------------ */

static pthread_mutex_t g_lock = PTHREAD_MUTEX_INITIALIZER;
static int g_ready;          /* py resolved, interpreter running, bootstrap loaded */
static int g_started;        /* this library started the interpreter (and finalises it at exit) */
static volatile int g_gone;  /* the interpreter was finalised: Python is not touched again */
static PyObject *g_boot;     /* the bootstrap module's globals */
static PyObject *g_make, *g_drain, *g_describe, *g_to_bytes, *g_from_bytes;
static wchar_t *g_program;   /* kept for the interpreter's lifetime */

static char *dupstr(const char *s)
{
    char *d = malloc(strlen(s ? s : "") + 1);
    if (d)
        strcpy(d, s ? s : "");
    return d;
}

/* ---- finding and starting Python --------------------------------------------------------------- */

static void *g_pylib; /* dlopen handle of libpython, or RTLD_DEFAULT */

static int resolve(void *h, char *err, size_t errlen)
{
#define SYM(field, name)                                                                  \
    do {                                                                                  \
        *(void **)&py.field = dlsym(h, name);                                             \
        if (!py.field) {                                                                  \
            snprintf(err, errlen, "the Python library has no function %s", name);        \
            return -1;                                                                    \
        }                                                                                 \
    } while (0)
    SYM(IsInitialized, "Py_IsInitialized");
    SYM(InitializeEx, "Py_InitializeEx");
    SYM(FinalizeEx, "Py_FinalizeEx");
    SYM(DecodeLocale, "Py_DecodeLocale");
    SYM(GetVersion, "Py_GetVersion");
    SYM(EvalSaveThread, "PyEval_SaveThread");
    SYM(GILEnsure, "PyGILState_Ensure");
    SYM(GILRelease, "PyGILState_Release");
    SYM(IncRef, "Py_IncRef");
    SYM(DecRef, "Py_DecRef");
    SYM(ListNew, "PyList_New");
    SYM(ListSetItem, "PyList_SetItem");
    SYM(ListGetItem, "PyList_GetItem");
    SYM(ListSize, "PyList_Size");
    SYM(ListAppend, "PyList_Append");
    SYM(TupleNew, "PyTuple_New");
    SYM(TupleSetItem, "PyTuple_SetItem");
    SYM(TupleGetItem, "PyTuple_GetItem");
    SYM(TupleSize, "PyTuple_Size");
    SYM(FloatFromDouble, "PyFloat_FromDouble");
    SYM(FloatAsDouble, "PyFloat_AsDouble");
    SYM(LongFromLong, "PyLong_FromLong");
    SYM(LongAsLong, "PyLong_AsLong");
    SYM(LongFromUnsignedLongLong, "PyLong_FromUnsignedLongLong");
    SYM(LongAsUnsignedLongLong, "PyLong_AsUnsignedLongLong");
    SYM(BoolFromLong, "PyBool_FromLong");
    SYM(IsTrue, "PyObject_IsTrue");
    SYM(CallObjArgs, "PyObject_CallFunctionObjArgs");
    SYM(GetAttrString, "PyObject_GetAttrString");
    SYM(UnicodeFromString, "PyUnicode_FromString");
    SYM(UnicodeDecodeFSDefault, "PyUnicode_DecodeFSDefault");
    SYM(UnicodeAsUTF8AndSize, "PyUnicode_AsUTF8AndSize");
    SYM(BytesFromStringAndSize, "PyBytes_FromStringAndSize");
    SYM(BytesAsString, "PyBytes_AsString");
    SYM(BytesSize, "PyBytes_Size");
    SYM(ErrOccurred, "PyErr_Occurred");
    SYM(ErrFetch, "PyErr_Fetch");
    SYM(ErrClear, "PyErr_Clear");
    SYM(ErrNormalize, "PyErr_NormalizeException");
    SYM(DictNew, "PyDict_New");
    SYM(DictGetItemString, "PyDict_GetItemString");
    SYM(DictSetItemString, "PyDict_SetItemString");
    SYM(ImportModule, "PyImport_ImportModule");
    SYM(SequenceList, "PySequence_List");
    SYM(RunStringFlags, "PyRun_StringFlags");
    SYM(SysSetObject, "PySys_SetObject");
    SYM(None, "_Py_NoneStruct");
    SYM(True, "_Py_TrueStruct");
#undef SYM
    /* deprecated since 3.11, absent in later versions: the sys.path set after start-up suffices */
    *(void **)&py.SetProgramName = dlsym(h, "Py_SetProgramName");
    return 0;
}

/* What an interpreter says about itself (one line each): major.minor, sys.executable, the number
 * of libpython files found, those files, then sys.path. */
static const char QUERY[] =
    "import os, sys, sysconfig\n"
    "v = sysconfig.get_config_var\n"
    "dirs = [d for d in (v('LIBDIR'), v('LIBPL'), os.path.join(sys.base_prefix, 'lib')) if d]\n"
    "if v('MULTIARCH') and v('LIBDIR'): dirs.append(os.path.join(v('LIBDIR'), v('MULTIARCH')))\n"
    "mm = '%d.%d' % sys.version_info[:2]\n"
    "names = [n for n in (v('INSTSONAME'), v('LDLIBRARY'), 'libpython%s.so.1.0' % mm, 'libpython%s.so' % mm) if n and '.so' in n]\n"
    "libs = []\n"
    "for d in dirs:\n"
    "    for n in names:\n"
    "        p = os.path.join(d, n)\n"
    "        if os.path.isfile(p) and p not in libs: libs.append(p)\n"
    "print(mm); print(sys.executable); print(len(libs))\n"
    "for p in libs: print(p)\n"
    "for p in sys.path: print(p)\n";

typedef struct {
    char version[16];
    char executable[PATH_MAX];
    char **libs;
    size_t nlibs;
    char **path;
    size_t npath;
} PyInfo;

static void free_info(PyInfo *info)
{
    for (size_t k = 0; k < info->nlibs; k++)
        free(info->libs[k]);
    for (size_t k = 0; k < info->npath; k++)
        free(info->path[k]);
    free(info->libs);
    free(info->path);
    memset(info, 0, sizeof *info);
}

static int is_executable(const char *p)
{
    struct stat st;
    return p && *p && stat(p, &st) == 0 && S_ISREG(st.st_mode) && access(p, X_OK) == 0;
}

/* Runs `python -c QUERY` and parses its answer; -1 with the reason in err. */
static int ask(const char *python, PyInfo *info, char *err, size_t errlen)
{
    int fds[2];
    pid_t pid;
    posix_spawn_file_actions_t fa;
    char *argv[] = {(char *)python, "-c", (char *)QUERY, NULL};
    memset(info, 0, sizeof *info);
    if (pipe(fds) != 0) {
        snprintf(err, errlen, "%s: cannot create a pipe (%s)", python, strerror(errno));
        return -1;
    }
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, fds[1], 1);
    posix_spawn_file_actions_addclose(&fa, fds[0]);
    posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
    int rc = posix_spawn(&pid, python, &fa, NULL, argv, environ);
    posix_spawn_file_actions_destroy(&fa);
    close(fds[1]);
    if (rc != 0) {
        close(fds[0]);
        snprintf(err, errlen, "%s does not run (%s)", python, strerror(rc));
        return -1;
    }
    size_t cap = 1 << 14, len = 0;
    char *out = malloc(cap);
    ssize_t got;
    while (out && (got = read(fds[0], out + len, cap - len - 1)) != 0) {
        if (got < 0) {
            if (errno == EINTR)
                continue;
            break;
        }
        len += (size_t)got;
        if (cap - len < 2) {
            char *more = realloc(out, cap *= 2);
            if (!more) {
                free(out);
                out = NULL;
            }
            out = more;
        }
    }
    close(fds[0]);
    int status = 0;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR)
        ;
    if (!out) {
        snprintf(err, errlen, "%s: out of memory", python);
        return -1;
    }
    out[len] = 0;
    /* split into lines */
    char *lines[4096];
    size_t nl = 0;
    for (char *p = out; *p && nl < 4096;) {
        char *q = strchr(p, '\n');
        lines[nl++] = p;
        if (!q)
            break;
        *q = 0;
        p = q + 1;
    }
    long nlibs = nl >= 3 ? strtol(lines[2], NULL, 10) : -1;
    if (nl < 3 || !strchr(lines[0], '.') || nlibs < 0 || (size_t)nlibs + 3 > nl) {
        snprintf(err, errlen, "%s did not answer as a Python 3 interpreter (exit status %d)", python,
                 WIFEXITED(status) ? WEXITSTATUS(status) : -1);
        free(out);
        return -1;
    }
    snprintf(info->version, sizeof info->version, "%s", lines[0]);
    snprintf(info->executable, sizeof info->executable, "%s", *lines[1] ? lines[1] : python);
    info->libs = calloc((size_t)nlibs + 1, sizeof(char *));
    info->path = calloc(nl, sizeof(char *));
    for (long k = 0; k < nlibs; k++)
        info->libs[info->nlibs++] = dupstr(lines[3 + k]);
    for (size_t k = 3 + (size_t)nlibs; k < nl; k++)
        info->path[info->npath++] = dupstr(lines[k]);
    free(out);
    if (nlibs == 0) {
        snprintf(err, errlen, "%s (Python %s) has no shared libpython (a static build cannot be embedded)",
                 python, info->version);
        free_info(info);
        return -1;
    }
    return 0;
}

static void append(char *buf, size_t cap, const char *fmt, ...)
{
    size_t len = strlen(buf);
    va_list ap;
    if (len + 1 >= cap)
        return;
    va_start(ap, fmt);
    vsnprintf(buf + len, cap - len, fmt, ap);
    va_end(ap);
}

/* The candidates, in order; each one tried is described in `looked` (the Fatal message). */
static int find_python(const char *resources, PyInfo *info, char *looked, size_t cap)
{
    char why[1024], path[PATH_MAX];
    const char *explicit_ = getenv("MARINE_FMU_PYTHON");
    looked[0] = 0;
    if (explicit_ && *explicit_) {
        if (ask(explicit_, info, why, sizeof why) == 0)
            return 0;
        append(looked, cap, "MARINE_FMU_PYTHON=%s: %s (when set, it is the only interpreter tried)", explicit_, why);
        return -1;
    }
    append(looked, cap, "MARINE_FMU_PYTHON: not set");
    /* the interpreter the FMU was built with */
    snprintf(path, sizeof path, "%s/export_python.txt", resources);
    FILE *f = fopen(path, "r");
    if (f) {
        char line[PATH_MAX] = "";
        if (fgets(line, sizeof line, f))
            line[strcspn(line, "\r\n")] = 0;
        fclose(f);
        if (!is_executable(line))
            append(looked, cap, "; the build's interpreter %s: not found", line);
        else if (ask(line, info, why, sizeof why) == 0)
            return 0;
        else
            append(looked, cap, "; the build's interpreter: %s", why);
    } else {
        append(looked, cap, "; the build's interpreter: %s not found", path);
    }
    const char *home = getenv("PYTHONHOME");
    if (home && *home) {
        char *colon = strchr(home, ':'); /* PYTHONHOME=prefix:exec_prefix */
        int n = colon ? (int)(colon - home) : (int)strlen(home);
        snprintf(path, sizeof path, "%.*s/bin/python3", n, home);
        if (!is_executable(path))
            append(looked, cap, "; PYTHONHOME=%s: no %s", home, path);
        else if (ask(path, info, why, sizeof why) == 0)
            return 0;
        else
            append(looked, cap, "; PYTHONHOME: %s", why);
    } else {
        append(looked, cap, "; PYTHONHOME: not set");
    }
    const char *p = getenv("PATH");
    if (p && *p) {
        char *dirs = dupstr(p), *save = NULL;
        for (char *d = strtok_r(dirs, ":", &save); d; d = strtok_r(NULL, ":", &save)) {
            snprintf(path, sizeof path, "%s/python3", *d ? d : ".");
            if (!is_executable(path))
                continue;
            if (ask(path, info, why, sizeof why) == 0) {
                free(dirs);
                return 0;
            }
            append(looked, cap, "; first python3 on PATH: %s", why);
            free(dirs);
            return -1;
        }
        free(dirs);
        append(looked, cap, "; python3 on PATH (%s): none", p);
    } else {
        append(looked, cap, "; PATH: not set");
    }
    return -1;
}

static void finalize_at_exit(void)
{
    if (!g_started || g_gone || !py.IsInitialized || !py.IsInitialized())
        return;
    pthread_mutex_lock(&g_lock);
    g_gone = 1;
    py.GILEnsure();
    py.FinalizeEx();
    pthread_mutex_unlock(&g_lock);
}

/* Keeps this library loaded until the process ends (its exit handler must outlive a dlclose). */
static void pin_self(void)
{
    Dl_info info;
    if (dladdr((void *)&finalize_at_exit, &info) && info.dli_fname)
        dlopen(info.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE);
}

static PyObject *boot_fn(const char *name)
{
    PyObject *f = py.DictGetItemString(g_boot, name);
    if (f)
        py.IncRef(f);
    return f;
}

/* With the GIL held: what the pending Python exception says (and clears it). */
static void exception_text(char *out, size_t cap)
{
    PyObject *t = NULL, *v = NULL, *tb = NULL;
    py.ErrFetch(&t, &v, &tb);
    if (t)
        py.ErrNormalize(&t, &v, &tb);
    snprintf(out, cap, "unknown Python error");
    if (v && g_describe) {
        PyObject *s = py.CallObjArgs(g_describe, v, NULL);
        if (s) {
            const char *c = py.UnicodeAsUTF8AndSize(s, NULL);
            if (c)
                snprintf(out, cap, "%s", c);
            py.DecRef(s);
        }
        py.ErrClear();
    } else if (t) {
        PyObject *s = py.GetAttrString(t, "__name__");
        const char *c = s ? py.UnicodeAsUTF8AndSize(s, NULL) : NULL;
        if (c)
            snprintf(out, cap, "%s", c);
        if (s)
            py.DecRef(s);
        py.ErrClear();
    }
    if (t)
        py.DecRef(t);
    if (v)
        py.DecRef(v);
    if (tb)
        py.DecRef(tb);
}

/* Makes Python usable and runs `bootstrap` (once per process and library copy); -1 with the reason in err. */
static int ensure_python(const char *resources, const char *bootstrap, char *err, size_t errlen)
{
    if (g_ready)
        return 0;
    if (g_gone) {
        snprintf(err, errlen, "the Python interpreter was already finalised (the process is exiting)");
        return -1;
    }
    int (*is_init)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    int host_python = is_init && is_init();
    PyInfo info;
    memset(&info, 0, sizeof info);
    if (host_python) {
        g_pylib = RTLD_DEFAULT;
        if (resolve(g_pylib, err, errlen) < 0)
            return -1;
    } else {
        char looked[3072];
        if (find_python(resources, &info, looked, sizeof looked) < 0) {
            snprintf(err, errlen, "no usable Python found; looked for %s", looked);
            return -1;
        }
        if (is_init) {
            /* libpython is in the process but not started: start that one */
            g_pylib = RTLD_DEFAULT;
        } else {
            char tried[2048] = "";
            for (size_t k = 0; k < info.nlibs && !g_pylib; k++) {
                g_pylib = dlopen(info.libs[k], RTLD_NOW | RTLD_GLOBAL);
                if (!g_pylib)
                    append(tried, sizeof tried, "%s%s", *tried ? "; " : "", dlerror());
            }
            if (!g_pylib) {
                snprintf(err, errlen, "cannot load the libpython of %s: %s", info.executable, tried);
                free_info(&info);
                return -1;
            }
        }
        if (resolve(g_pylib, err, errlen) < 0) {
            free_info(&info);
            return -1;
        }
        size_t vl = strlen(info.version);
        const char *have = py.GetVersion();
        if (strncmp(have, info.version, vl) != 0 || have[vl] != '.') {
            snprintf(err, errlen, "the libpython loaded is Python %.20s, but %s is Python %s", have,
                     info.executable, info.version);
            free_info(&info);
            return -1;
        }
        if (py.SetProgramName) {
            g_program = py.DecodeLocale(info.executable, NULL);
            if (g_program)
                py.SetProgramName(g_program);
        }
        py.InitializeEx(0); /* 0: leave the host's signal handlers alone */
        g_started = 1;
        /* the interpreter's own sys.path (a venv's site-packages) and executable */
        PyObject *list = py.ListNew(0);
        for (size_t k = 0; list && k < info.npath; k++) {
            PyObject *s = py.UnicodeDecodeFSDefault(info.path[k]);
            if (s) {
                py.ListAppend(list, s);
                py.DecRef(s);
            }
        }
        if (list) {
            py.SysSetObject("path", list);
            py.DecRef(list);
        }
        PyObject *exe = py.UnicodeDecodeFSDefault(info.executable);
        if (exe) {
            py.SysSetObject("executable", exe);
            py.DecRef(exe);
        }
        free_info(&info);
        py.ErrClear();
        py.EvalSaveThread();
        pin_self();
        atexit(finalize_at_exit);
    }
    PyGILState_STATE gil = py.GILEnsure();
    PyObject *globals = py.DictNew();
    PyObject *builtins = py.ImportModule("builtins");
    int ok = globals && builtins && py.DictSetItemString(globals, "__builtins__", builtins) == 0 &&
             py.DictSetItemString(globals, "__name__", py.UnicodeFromString("_marine_fmu_export")) == 0;
    if (builtins)
        py.DecRef(builtins);
    PyObject *r = ok ? py.RunStringFlags(bootstrap, PY_FILE_INPUT, globals, globals, NULL) : NULL;
    if (!r) {
        char text[1024];
        exception_text(text, sizeof text);
        snprintf(err, errlen, "the export library's Python code failed: %s", text);
        if (globals)
            py.DecRef(globals);
        py.GILRelease(gil);
        return -1;
    }
    py.DecRef(r);
    g_boot = globals;
    g_make = boot_fn("make");
    g_drain = boot_fn("drain");
    g_describe = boot_fn("describe");
    g_to_bytes = boot_fn("to_bytes");
    g_from_bytes = boot_fn("from_bytes");
    py.GILRelease(gil);
    __atomic_store_n(&g_ready, 1, __ATOMIC_RELEASE);
    return 0;
}

#endif /* MARINE_FMU_PYEMBED_H */
