/* A minimal FMI 2.0 co-simulation shell for the stand-in "third-party" FMUs of the tests.
 *
 * It plays the part of the C code a Modelica tool or Simulink Coder exports: every FMI 2.0
 * function is exported under its plain name, Real variables live in one array indexed by value
 * reference, and the model file that includes this shell supplies, before the #include:
 *
 *   #define N_REALS  n                  number of Real variables (value references 0 .. n-1)
 *   #define N_STATES m                  number of hidden states (m >= 1; use 1 if none)
 *   static const double START[N_REALS]; start values
 * and after it the three functions (the Model struct is defined by the shell):
 *   static int  model_init(Model *m, char *msg, size_t len);  check parameters, set the state
 *                                        from them; return 0, or 1 with a message in msg
 *   static void model_outputs(Model *m); compute outputs into m->r from the state and inputs
 *   static void model_step(Model *m, double h); advance the state over h with inputs held
 *
 * Optionally, CS_ON_INSTANTIATE and CS_ON_FREE: a statement run first in fmi2Instantiate and
 * fmi2FreeInstance (the misbehaving FMUs of bad_cs.c); CS_DISCARD(m, t, h): a condition under
 * which fmi2DoStep returns fmi2Discard without stepping (discard_lag.c).
 *
 * Only Real variables exist; Integer/Boolean/String access with nvr > 0 is an error.
 * Compiled with -DLOG_EACH_STEP it logs one OK message per doStep while logging is on (a chatty
 * export); with -DREPORT_CATEGORIES fmi2SetDebugLogging logs, as a Warning, the categories given.
 * Get/set FMU state is supported (a copy of the whole model struct); serialisation is not.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

typedef struct {
    double r[N_REALS];           /* every Real variable, indexed by value reference */
    double x[N_STATES];          /* hidden state */
    double time;
    int initialized;
    /* not part of the saved FMU state: */
    char *instance_name;
    const fmi2CallbackFunctions *cb;
    int logging_on;
} Model;

/* supplied by the model file after the #include */
static int model_init(Model *m, char *msg, size_t len);
static void model_outputs(Model *m);
static void model_step(Model *m, double h);
#ifdef MODEL_DIRECTIONAL
/* -DMODEL_DIRECTIONAL (or #define before the #include): fmi2GetDirectionalDerivative, 0 on success */
static int model_directional(Model *m, const fmi2ValueReference *unknowns, size_t nu,
                             const fmi2ValueReference *knowns, size_t nk, const fmi2Real *dv, fmi2Real *dz);
#endif

static void model_log(Model *m, fmi2Status status, const char *category, const char *msg) {
    if (m->cb && m->cb->logger && (m->logging_on || status >= fmi2Error))
        m->cb->logger(m->cb->componentEnvironment, m->instance_name, status, category, "%s", msg);
}

#define CHECK_NVR(type)                                                                    \
    if (nvr > 0) {                                                                         \
        model_log((Model *)c, fmi2Error, "logStatusError", "no " type " variables exist"); \
        return fmi2Error;                                                                  \
    }                                                                                      \
    return fmi2OK;

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    Model *m = (Model *)c;
    m->logging_on = on;
#ifdef REPORT_CATEGORIES
    /* -DREPORT_CATEGORIES: say, at Warning status, which categories the importer enabled */
    char list[512] = "";
    for (size_t i = 0; i < n; i++) {
        if (i)
            strncat(list, ",", sizeof list - strlen(list) - 1);
        strncat(list, cats[i] ? cats[i] : "(null)", sizeof list - strlen(list) - 1);
    }
    if (m->cb && m->cb->logger)
        m->cb->logger(m->cb->componentEnvironment, m->instance_name, fmi2Warning, "logStatusWarning",
                      "fmi2SetDebugLogging(loggingOn = %d, %u categories: %s)", (int)on, (unsigned)n, list);
#endif
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging_on) {
#ifdef CS_ON_INSTANTIATE
    CS_ON_INSTANTIATE;             /* a model file's misbehaviour (bad_cs.c) */
#endif
    if (type != fmi2CoSimulation) {
        if (cb && cb->logger)
            cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                       "expected fmi2CoSimulation, got model exchange (not supported)");
        return NULL;
    }
    Model *m = (Model *)calloc(1, sizeof(Model));
    if (!m) return NULL;
    m->instance_name = strdup(name ? name : "");
    m->cb = cb;
    m->logging_on = logging_on;
    memcpy(m->r, START, sizeof(m->r));
    return m;
}

void fmi2FreeInstance(fmi2Component c) {
    Model *m = (Model *)c;
#ifdef CS_ON_FREE
    CS_ON_FREE;
#endif
    if (!m) return;
    free(m->instance_name);
    free(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean stop_defined, fmi2Real stop) {
    ((Model *)c)->time = t0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    char msg[256] = "";
    model_init((Model *)c, msg, sizeof msg); /* outputs readable in initialization mode */
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Model *m = (Model *)c;
    char msg[256] = "";
    if (model_init(m, msg, sizeof msg)) {
        model_log(m, fmi2Error, "logStatusError", msg);
        return fmi2Error;
    }
    m->initialized = 1;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }

fmi2Status fmi2Reset(fmi2Component c) {
    Model *m = (Model *)c;
    memcpy(m->r, START, sizeof(m->r));
    m->initialized = 0;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Model *m = (Model *)c;
    model_outputs(m);
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_REALS) {
            model_log(m, fmi2Error, "logStatusError", "fmi2GetReal: unknown value reference");
            return fmi2Error;
        }
        value[i] = m->r[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Model *m = (Model *)c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_REALS) {
            model_log(m, fmi2Error, "logStatusError", "fmi2SetReal: unknown value reference");
            return fmi2Error;
        }
        m->r[vr[i]] = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer v[]) { CHECK_NVR("Integer") }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean v[]) { CHECK_NVR("Boolean") }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String v[]) { CHECK_NVR("String") }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer v[]) { CHECK_NVR("Integer") }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean v[]) { CHECK_NVR("Boolean") }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String v[]) { CHECK_NVR("String") }

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Model *m = (Model *)c;
    Model *s = *state ? (Model *)*state : (Model *)malloc(sizeof(Model));
    if (!s) return fmi2Error;
    memcpy(s, m, sizeof(Model));
    s->instance_name = NULL;
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Model *m = (Model *)c, *s = (Model *)state;
    memcpy(m->r, s->r, sizeof(m->r));
    memcpy(m->x, s->x, sizeof(m->x));
    m->time = s->time;
    m->initialized = s->initialized;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    free(*state);
    *state = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) { return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size) { return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *s) { return fmi2Error; }

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
#ifdef MODEL_DIRECTIONAL
    /* a model file that defines it: dz (the unknowns u[]) = d(u[])/d(z[]) . dv, z[] the knowns */
    return model_directional((Model *)c, u, nu, z, nz, dv, dz) ? fmi2Error : fmi2OK;
#else
    return fmi2Error;
#endif
}

/* co-simulation */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) { return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) { return fmi2Error; }

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Model *m = (Model *)c;
    if (!m->initialized) {
        model_log(m, fmi2Error, "logStatusError", "fmi2DoStep called before fmi2ExitInitializationMode");
        return fmi2Error;
    }
    if (!(h > 0)) {
        model_log(m, fmi2Error, "logStatusError", "fmi2DoStep: expected a step size > 0");
        return fmi2Error;
    }
#ifdef CS_DISCARD
    if (CS_DISCARD(m, t, h)) {
        return fmi2Discard;
    }
#endif
    model_step(m, h);
    m->time = t + h;
#ifdef LOG_EACH_STEP
    /* -DLOG_EACH_STEP: a chatty FMU, one OK message per doStep while logging is on, whichever
     * categories were enabled (as many exports do); formatted by the importer's logger */
    if (m->logging_on && m->cb && m->cb->logger)
        m->cb->logger(m->cb->componentEnvironment, m->instance_name, fmi2OK, "logEvents",
                      "doStep from t = %g to t = %g", t, t + h);
#endif
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    if (s == fmi2LastSuccessfulTime) { *v = ((Model *)c)->time; return fmi2OK; }
    return fmi2Discard;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) { return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) { return fmi2Discard; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) { return fmi2Discard; }

/* model exchange: not provided (a co-simulation-only FMU still exports the symbols) */
fmi2Status fmi2EnterEventMode(fmi2Component c) { return fmi2Error; }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e) { return fmi2Error; }
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { return fmi2Error; }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean n, fmi2Boolean *e, fmi2Boolean *t) { return fmi2Error; }
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { return fmi2Error; }
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) { return fmi2Error; }
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real d[], size_t nx) { return fmi2Error; }
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real e[], size_t ni) { return fmi2Error; }
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) { return fmi2Error; }
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) { return fmi2Error; }
