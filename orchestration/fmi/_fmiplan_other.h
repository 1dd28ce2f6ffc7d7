/* The primitives of a plan that are no FMI call, included by _fmiplan.c (one translation unit).
 *
 * K_LIN, K_MAP: a connection's transformation (master/transforms.py), written into the slot of
 * ext its input is set from; K_COPY: n values of ext copied into the slots of recorded inputs
 * (master/recorded.py: an input is recorded as the value the master sets, at the tick it is set);
 * K_ITEMS: the check that the value an Enumeration input is set from is one of its items (an
 * integer output drives it: master/items.py), which stops the plan with R_ITEM if not; K_PY, K_PYSTEP: an operation without a plan of its own, called as
 * its Python closure with the GIL held (master/cloop.py). */

/* the items of a K_LIN or K_MAP primitive (see parse_op in _fmiplan.c) */
static int parse_transform(PyObject *t, Op *op)
{
    op->dst = (const Py_ssize_t *)addr(t, 5);
    op->n = (size_t)PyLong_AsSize_t(PyTuple_GET_ITEM(t, 6));
    op->src0 = (const Py_ssize_t *)addr(t, 7);
    op->src1 = (const Py_ssize_t *)addr(t, 8);
    op->buf = (double *)addr(t, 9);
    op->values = addr(t, 10);
    if (PyErr_Occurred())
        return -1;
    if (op->kind == K_ITEMS) {
        if (op->buf == NULL || op->n < 1) {
            PyErr_SetString(PyExc_ValueError, "Plan: expected an item check's values, got null");
            return -1;
        }
        return 0;
    }
    if (op->kind == K_COPY) {
        if (op->dst == NULL || op->n < 1) {
            PyErr_SetString(PyExc_ValueError, "Plan: expected a copy's slots and a count >= 1, got null");
            return -1;
        }
        return 0;
    }
    if (op->dst == NULL || op->buf == NULL || (op->kind == K_LIN ? op->n != 1 : op->n < 1 || op->values == NULL)) {
        PyErr_SetString(PyExc_ValueError,
                        "Plan: expected a transformation's slot, its factor and offset or its map's values, got null");
        return -1;
    }
    return 0;
}

/* the items of a K_PY or K_PYSTEP primitive: its two closures, kept alive by the plan */
static int parse_python(PyObject *t, Op *op)
{
    op->py1 = PyTuple_GET_ITEM(t, 3);
    op->py0 = PyTuple_GET_ITEM(t, 4);
    if (!PyCallable_Check(op->py1) || !PyCallable_Check(op->py0)) {
        op->py0 = op->py1 = NULL;
        PyErr_SetString(PyExc_TypeError, "Plan: expected the two closures of a Python operation, got no callable");
        return -1;
    }
    Py_INCREF(op->py0);
    Py_INCREF(op->py1);
    op->hold_gil = 1;
    return 0;
}

/* a connection's transformation from ext[src[0]] into its slot, as transforms.Transform.apply
 * computes it: x * factor, rounded, + offset, rounded (no FMA); the last listed value that equals x */
static void transform(Plan *p, const Op *op, const Py_ssize_t *src)
{
    if (op->kind == K_COPY) {
        for (size_t j = 0; j < op->n; j++)
            p->ext[op->dst[j]] = p->ext[src[j]];
        return;
    }
    double x = p->ext[src[0]];
    if (op->kind == K_LIN) {
        double y = x * op->buf[0];
        p->ext[op->dst[0]] = y + op->buf[1];
        return;
    }
    double y = x;
    const double *targets = (const double *)op->values;
    for (size_t j = 0; j < op->n; j++)
        if (x == op->buf[j])
            y = targets[j];
    p->ext[op->dst[0]] = y;
}

/* an operation's Python closure, op(t) or op(t, dt), with the GIL held; -1 with its exception set */
static int call_python(Plan *p, const Op *op, long long k, double t)
{
    PyObject *args[2] = {PyFloat_FromDouble(t), NULL};
    size_t nargs = 1;
    if (args[0] == NULL)
        return -1;
    if (op->kind == K_PYSTEP) {
        args[1] = PyFloat_FromDouble(step_size(p, op, k));
        if (args[1] == NULL) {
            Py_DECREF(args[0]);
            return -1;
        }
        nargs = 2;
    }
    PyObject *r = PyObject_Vectorcall(k == 0 ? op->py0 : op->py1, args, nargs, NULL);
    Py_DECREF(args[0]);
    Py_XDECREF(args[1]);
    if (r == NULL)
        return -1;
    Py_DECREF(r);
    return 0;
}

/* a primitive that is no FMI call (a transformation, a Python closure); 0, or 1 with `stop` filled */
static int run_other(Plan *p, Py_ssize_t i, long long k, double t, Stop *stop)
{
    Op *op = &p->ops[i];
    double a = p->times ? now() : 0.0;
    int failed = 0;
    if (op->kind == K_ITEMS) {
        const Py_ssize_t *src = k == 0 ? op->src0 : op->src1;
        int found = src == NULL;
        for (size_t j = 0; !found && j < op->n; j++)
            found = p->ext[src[0]] == op->buf[j];
        if (p->times)
            p->times[i] += now() - a;
        if (found)
            return 0;
        stop->reason = R_ITEM;
        stop->status = 0;
        stop->op = i;
        stop->k = k;
        return 1;
    }
    if (op->kind == K_LIN || op->kind == K_MAP || op->kind == K_COPY) {
        const Py_ssize_t *src = k == 0 ? op->src0 : op->src1;
        if (src != NULL)
            transform(p, op, src);
    } else {
        failed = call_python(p, op, k, t) < 0;
    }
    if (p->times)
        p->times[i] += now() - a;
    if (!failed)
        return 0;
    stop->reason = R_RAISED;
    stop->status = 0;
    stop->op = i;
    stop->k = k;
    return 1;
}
