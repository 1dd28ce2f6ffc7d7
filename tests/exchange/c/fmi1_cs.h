/* A minimal FMI 1.0 co-simulation shell for the stand-in FMI 1.0 FMUs of the tests.
 *
 * Same contract as fmi2_cs.h (the model file defines N_REALS, N_STATES, START before including
 * it and model_init / model_outputs / model_step after), so one model source builds as an FMI 1.0
 * or an FMI 2.0 FMU. FMI 1.0 exports every function under "<modelIdentifier>_fmi<Name>": compile
 * with -DMODEL_IDENTIFIER=<id>. No FMI 1.0 header is shipped with FMPy, so the few types and the
 * callback struct the standard defines are declared here.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef MODEL_IDENTIFIER
#error "compile with -DMODEL_IDENTIFIER=<the modelIdentifier of modelDescription.xml>"
#endif
#define FMI1_PASTE(a, b) a##_##b
#define FMI1_NAME(a, b) FMI1_PASTE(a, b)
#define FMI1(name) FMI1_NAME(MODEL_IDENTIFIER, name)
#define FMI1_EXPORT __attribute__((visibility("default")))

/* FMI 1.0 platform types (fmiPlatformTypes.h, "standard32") */
typedef void *fmiComponent;
typedef unsigned int fmiValueReference;
typedef double fmiReal;
typedef int fmiInteger;
typedef char fmiBoolean;
typedef const char *fmiString;
#define fmiTrue 1
#define fmiFalse 0

typedef enum { fmiOK, fmiWarning, fmiDiscard, fmiError, fmiFatal, fmiPending } fmiStatus;
typedef enum { fmiDoStepStatus, fmiPendingStatus, fmiLastSuccessfulTime } fmiStatusKind;

typedef void (*fmiCallbackLogger)(fmiComponent c, fmiString instanceName, fmiStatus status, fmiString category,
                                  fmiString message, ...);
typedef void *(*fmiCallbackAllocateMemory)(size_t nobj, size_t size);
typedef void (*fmiCallbackFreeMemory)(void *obj);
typedef void (*fmiStepFinished)(fmiComponent c, fmiStatus status);
typedef struct {
    fmiCallbackLogger logger;
    fmiCallbackAllocateMemory allocateMemory;
    fmiCallbackFreeMemory freeMemory;
    fmiStepFinished stepFinished;
} fmiCallbackFunctions;

typedef struct {
    double r[N_REALS];           /* every Real variable, indexed by value reference */
    double x[N_STATES];          /* hidden state */
    double time;
    int initialized;
    char *instance_name;
    fmiCallbackFunctions cb;     /* FMI 1.0 passes the struct by value: keep a copy */
    int logging_on;
} Model;

static int model_init(Model *m, char *msg, size_t len);
static void model_outputs(Model *m);
static void model_step(Model *m, double h);

static void model_log(Model *m, fmiStatus status, const char *category, const char *msg) {
    if (m->cb.logger && (m->logging_on || status >= fmiError))
        m->cb.logger(m, m->instance_name, status, category, "%s", msg);
}

#define NO_VARIABLES(type)                                                           \
    if (nvr > 0) {                                                                   \
        model_log((Model *)c, fmiError, "error", "no " type " variables exist");     \
        return fmiError;                                                             \
    }                                                                                \
    return fmiOK;

FMI1_EXPORT const char *FMI1(fmiGetTypesPlatform)(void) { return "standard32"; }
FMI1_EXPORT const char *FMI1(fmiGetVersion)(void) { return "1.0"; }

FMI1_EXPORT fmiComponent FMI1(fmiInstantiateSlave)(fmiString name, fmiString guid, fmiString location,
                                                   fmiString mime, fmiReal timeout, fmiBoolean visible,
                                                   fmiBoolean interactive, fmiCallbackFunctions functions,
                                                   fmiBoolean logging_on) {
    Model *m = (Model *)calloc(1, sizeof(Model));
    if (!m) return NULL;
    m->instance_name = strdup(name ? name : "");
    m->cb = functions;
    m->logging_on = logging_on;
    memcpy(m->r, START, sizeof(m->r));
    return m;
}

FMI1_EXPORT fmiStatus FMI1(fmiInitializeSlave)(fmiComponent c, fmiReal t0, fmiBoolean stop_defined, fmiReal stop) {
    Model *m = (Model *)c;
    char msg[256] = "";
    if (model_init(m, msg, sizeof msg)) {
        model_log(m, fmiError, "error", msg);
        return fmiError;
    }
    m->time = t0;
    m->initialized = 1;
    return fmiOK;
}

FMI1_EXPORT fmiStatus FMI1(fmiTerminateSlave)(fmiComponent c) { return fmiOK; }

FMI1_EXPORT fmiStatus FMI1(fmiResetSlave)(fmiComponent c) {
    Model *m = (Model *)c;
    memcpy(m->r, START, sizeof(m->r));
    m->initialized = 0;
    return fmiOK;
}

FMI1_EXPORT void FMI1(fmiFreeSlaveInstance)(fmiComponent c) {
    Model *m = (Model *)c;
    if (!m) return;
    free(m->instance_name);
    free(m);
}

FMI1_EXPORT fmiStatus FMI1(fmiSetDebugLogging)(fmiComponent c, fmiBoolean on) {
    ((Model *)c)->logging_on = on;
    return fmiOK;
}

FMI1_EXPORT fmiStatus FMI1(fmiGetReal)(fmiComponent c, const fmiValueReference vr[], size_t nvr, fmiReal value[]) {
    Model *m = (Model *)c;
    model_outputs(m);
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_REALS) {
            model_log(m, fmiError, "error", "fmiGetReal: unknown value reference");
            return fmiError;
        }
        value[i] = m->r[vr[i]];
    }
    return fmiOK;
}

FMI1_EXPORT fmiStatus FMI1(fmiSetReal)(fmiComponent c, const fmiValueReference vr[], size_t nvr,
                                       const fmiReal value[]) {
    Model *m = (Model *)c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_REALS) {
            model_log(m, fmiError, "error", "fmiSetReal: unknown value reference");
            return fmiError;
        }
        m->r[vr[i]] = value[i];
    }
    return fmiOK;
}

FMI1_EXPORT fmiStatus FMI1(fmiGetInteger)(fmiComponent c, const fmiValueReference vr[], size_t nvr, fmiInteger v[]) { NO_VARIABLES("Integer") }
FMI1_EXPORT fmiStatus FMI1(fmiGetBoolean)(fmiComponent c, const fmiValueReference vr[], size_t nvr, fmiBoolean v[]) { NO_VARIABLES("Boolean") }
FMI1_EXPORT fmiStatus FMI1(fmiGetString)(fmiComponent c, const fmiValueReference vr[], size_t nvr, fmiString v[]) { NO_VARIABLES("String") }
FMI1_EXPORT fmiStatus FMI1(fmiSetInteger)(fmiComponent c, const fmiValueReference vr[], size_t nvr, const fmiInteger v[]) { NO_VARIABLES("Integer") }
FMI1_EXPORT fmiStatus FMI1(fmiSetBoolean)(fmiComponent c, const fmiValueReference vr[], size_t nvr, const fmiBoolean v[]) { NO_VARIABLES("Boolean") }
FMI1_EXPORT fmiStatus FMI1(fmiSetString)(fmiComponent c, const fmiValueReference vr[], size_t nvr, const fmiString v[]) { NO_VARIABLES("String") }

FMI1_EXPORT fmiStatus FMI1(fmiSetRealInputDerivatives)(fmiComponent c, const fmiValueReference vr[], size_t nvr,
                                                       const fmiInteger order[], const fmiReal value[]) { return fmiError; }
FMI1_EXPORT fmiStatus FMI1(fmiGetRealOutputDerivatives)(fmiComponent c, const fmiValueReference vr[], size_t nvr,
                                                        const fmiInteger order[], fmiReal value[]) { return fmiError; }
FMI1_EXPORT fmiStatus FMI1(fmiCancelStep)(fmiComponent c) { return fmiError; }

FMI1_EXPORT fmiStatus FMI1(fmiDoStep)(fmiComponent c, fmiReal t, fmiReal h, fmiBoolean new_step) {
    Model *m = (Model *)c;
    if (!m->initialized) {
        model_log(m, fmiError, "error", "fmiDoStep called before fmiInitializeSlave");
        return fmiError;
    }
    if (!(h > 0)) {
        model_log(m, fmiError, "error", "fmiDoStep: expected a step size > 0");
        return fmiError;
    }
    model_step(m, h);
    m->time = t + h;
    return fmiOK;
}

FMI1_EXPORT fmiStatus FMI1(fmiGetStatus)(fmiComponent c, const fmiStatusKind s, fmiStatus *v) { return fmiDiscard; }
FMI1_EXPORT fmiStatus FMI1(fmiGetRealStatus)(fmiComponent c, const fmiStatusKind s, fmiReal *v) {
    if (s == fmiLastSuccessfulTime) { *v = ((Model *)c)->time; return fmiOK; }
    return fmiDiscard;
}
FMI1_EXPORT fmiStatus FMI1(fmiGetIntegerStatus)(fmiComponent c, const fmiStatusKind s, fmiInteger *v) { return fmiDiscard; }
FMI1_EXPORT fmiStatus FMI1(fmiGetBooleanStatus)(fmiComponent c, const fmiStatusKind s, fmiBoolean *v) { return fmiDiscard; }
FMI1_EXPORT fmiStatus FMI1(fmiGetStringStatus)(fmiComponent c, const fmiStatusKind s, fmiString *v) { return fmiDiscard; }
