/* Direct calls of an FMU's per-step FMI 2.0 functions for the master's hot loop.
 *
 * The master (Fmi2CModule in orchestration/fmi/calls.py) calls fmi2SetReal, fmi2GetReal and
 * fmi2DoStep of every FMU once per communication step. Through ctypes each call costs about 1 us in the loop (argument
 * conversion, a libffi call interface built per call); this module calls the function pointer
 * directly, which costs well under 0.1 us. It is optional: without it (no compiler at install
 * time) the master uses ctypes and gives the same results.
 *
 * The GIL is held during the call, as ctypes.PyDLL does. The master uses this module only for
 * FMUs exported by PythonFMU, whose binary takes the GIL for the whole call anyway; any other FMU
 * keeps ctypes.CDLL, which releases it.
 *
 * Every argument is a Python int: function and array addresses as ctypes gives them
 * (ctypes.cast(fn, c_void_p).value, ctypes.addressof(array), ndarray.ctypes.data).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stddef.h>

typedef int (*vr_values_fn)(void *, const unsigned int *, size_t, double *);
typedef int (*do_step_fn)(void *, double, double, int);

/* The common head of every call: the argument count, then the leading pointer arguments (the
 * function first, which must not be null). Returns -1 with a Python error set. */
static int parse_head(const char *signature, PyObject *const *args, Py_ssize_t nargs, Py_ssize_t want,
                      Py_ssize_t nptr, void **out)
{
    if (nargs != want) {
        PyErr_Format(PyExc_TypeError, "%s takes %zd arguments, got %zd", signature, want, nargs);
        return -1;
    }
    for (Py_ssize_t i = 0; i < nptr; i++) {
        out[i] = PyLong_AsVoidPtr(args[i]);
        if (out[i] == NULL && PyErr_Occurred())
            return -1;
    }
    if (out[0] == NULL) {
        PyErr_Format(PyExc_ValueError, "%s: null function pointer", signature);
        return -1;
    }
    return 0;
}

/* result of a call into the FMU: its status, or the Python error the library left set */
static PyObject *status_or_error(int status)
{
    if (PyErr_Occurred())
        return NULL;
    return PyLong_FromLong(status);
}

/* vr_values(fn, component, vrs, nvr, values) -> status: fmi2SetReal / fmi2GetReal */
static PyObject *vr_values(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    void *p[4];
    size_t nvr;
    (void)self;
    if (parse_head("vr_values(fn, component, vrs, nvr, values)", args, nargs, 5, 3, p) < 0)
        return NULL;
    nvr = PyLong_AsSize_t(args[3]);
    if (nvr == (size_t)-1 && PyErr_Occurred())
        return NULL;
    p[3] = PyLong_AsVoidPtr(args[4]);
    if (p[3] == NULL && PyErr_Occurred())
        return NULL;
    return status_or_error(((vr_values_fn)p[0])(p[1], (const unsigned int *)p[2], nvr, (double *)p[3]));
}

/* do_step(fn, component, t, h) -> status: fmi2DoStep with noSetFMUStatePriorToCurrentPoint true */
static PyObject *do_step(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    void *p[2];
    double t, h;
    (void)self;
    if (parse_head("do_step(fn, component, t, h)", args, nargs, 4, 2, p) < 0)
        return NULL;
    t = PyFloat_AsDouble(args[2]);
    if (t == -1.0 && PyErr_Occurred())
        return NULL;
    h = PyFloat_AsDouble(args[3]);
    if (h == -1.0 && PyErr_Occurred())
        return NULL;
    return status_or_error(((do_step_fn)p[0])(p[1], t, h, 1));
}

static PyMethodDef methods[] = {
    {"vr_values", (PyCFunction)(void (*)(void))vr_values, METH_FASTCALL,
     "vr_values(fn, component, vrs, nvr, values) -> status: call fmi2SetReal or fmi2GetReal."},
    {"do_step", (PyCFunction)(void (*)(void))do_step, METH_FASTCALL,
     "do_step(fn, component, t, h) -> status: call fmi2DoStep (noSetFMUStatePriorToCurrentPoint = true)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_fmicall",
    "Direct calls of FMI 2.0 set/get/doStep function pointers (optional accelerator of the master).",
    -1, methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__fmicall(void)
{
    return PyModule_Create(&module);
}
