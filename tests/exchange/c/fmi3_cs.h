/* A minimal FMI 3.0 co-simulation shell for the stand-in "third-party" FMUs of the tests: the
 * FMI 3.0 counterpart of fmi2_cs.h, with the same model interface, so a model file written for
 * that shell builds as an FMI 3.0 FMU with -DFMI_SHELL='"fmi3_cs.h"'.
 *
 * Every FMI 3.0 function is exported under its plain name (an importer such as FMPy looks every
 * one up). Float64 variables live in one array indexed by value reference; value reference
 * N_REALS is the independent variable time (read only). The model file supplies, before the
 * #include, N_REALS, N_STATES and START[N_REALS], and after it model_init, model_outputs and
 * model_step (see fmi2_cs.h); with MODEL_DIRECTIONAL defined, also model_directional, which
 * fmi3GetDirectionalDerivative calls for scalar unknowns and knowns (nSeed = nKnowns,
 * nSensitivity = nUnknowns).
 *
 * Co-simulation only, without event mode, clocks or intermediate update: those calls return
 * fmi3Error. Only Float64 variables exist; other types with nValueReferences > 0 are an error.
 * Get/set FMU state is supported (a copy of the model); serialisation is not.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

typedef struct {
    double r[N_REALS];           /* every Float64 variable, indexed by value reference */
    double x[N_STATES];          /* hidden state */
    double time;
    int initialized;
    /* not part of the saved FMU state: */
    char *instance_name;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback logger;
    int logging_on;
} Model;

static int model_init(Model *m, char *msg, size_t len);
static void model_outputs(Model *m);
static void model_step(Model *m, double h);
#ifdef MODEL_DIRECTIONAL
static int model_directional(Model *m, const fmi3ValueReference *unknowns, size_t nu,
                             const fmi3ValueReference *knowns, size_t nk, const fmi3Float64 *dv, fmi3Float64 *dz);
#endif

static void model_log(Model *m, fmi3Status status, const char *category, const char *msg) {
    if (m->logger && (m->logging_on || status >= fmi3Error))
        m->logger(m->env, status, category, msg);
}

static fmi3Status error(fmi3Instance c, const char *msg) {
    model_log((Model *)c, fmi3Error, "logStatusError", msg);
    return fmi3Error;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cats[]) {
    ((Model *)c)->logging_on = on;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                         fmi3Boolean logging_on, fmi3Boolean event_mode_used,
                                         fmi3Boolean early_return_allowed, const fmi3ValueReference required[],
                                         size_t n_required, fmi3InstanceEnvironment env,
                                         fmi3LogMessageCallback logger, fmi3IntermediateUpdateCallback update) {
    if (event_mode_used) {
        if (logger) logger(env, fmi3Error, "logStatusError", "event mode is not supported");
        return NULL;
    }
    Model *m = (Model *)calloc(1, sizeof(Model));
    if (!m) return NULL;
    m->instance_name = strdup(name ? name : "");
    m->env = env;
    m->logger = logger;
    m->logging_on = logging_on;
    memcpy(m->r, START, sizeof(m->r));
    return m;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources,
                                          fmi3Boolean visible, fmi3Boolean logging_on, fmi3InstanceEnvironment env,
                                          fmi3LogMessageCallback logger) {
    if (logger) logger(env, fmi3Error, "logStatusError", "model exchange is not supported");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String resources,
                                               fmi3Boolean visible, fmi3Boolean logging_on,
                                               fmi3InstanceEnvironment env, fmi3LogMessageCallback logger,
                                               fmi3ClockUpdateCallback clock_update,
                                               fmi3LockPreemptionCallback lock, fmi3UnlockPreemptionCallback unlock) {
    if (logger) logger(env, fmi3Error, "logStatusError", "scheduled execution is not supported");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance c) {
    Model *m = (Model *)c;
    if (!m) return;
    free(m->instance_name);
    free(m);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tol_defined, fmi3Float64 tol, fmi3Float64 t0,
                                       fmi3Boolean stop_defined, fmi3Float64 stop) {
    Model *m = (Model *)c;
    char msg[256] = "";
    m->time = t0;
    model_init(m, msg, sizeof msg); /* outputs readable in initialization mode */
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    Model *m = (Model *)c;
    char msg[256] = "";
    if (model_init(m, msg, sizeof msg)) return error(c, msg);
    m->initialized = 1;
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance c) { return error(c, "event mode is not supported"); }
fmi3Status fmi3Terminate(fmi3Instance c) { return fmi3OK; }

fmi3Status fmi3Reset(fmi3Instance c) {
    Model *m = (Model *)c;
    memcpy(m->r, START, sizeof(m->r));
    m->initialized = 0;
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 v[], size_t nv) {
    Model *m = (Model *)c;
    if (nv != nvr) return error(c, "fmi3GetFloat64: expected nValues = nValueReferences (scalars only)");
    model_outputs(m);
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] > N_REALS) return error(c, "fmi3GetFloat64: unknown value reference");
        v[i] = vr[i] == N_REALS ? m->time : m->r[vr[i]];
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 v[], size_t nv) {
    Model *m = (Model *)c;
    if (nv != nvr) return error(c, "fmi3SetFloat64: expected nValues = nValueReferences (scalars only)");
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_REALS) return error(c, "fmi3SetFloat64: unknown or read-only value reference");
        m->r[vr[i]] = v[i];
    }
    return fmi3OK;
}

/* the types this shell has no variables of */
#define NO_VARIABLES(verb, name, T)                                                                          \
    fmi3Status fmi3##verb##name(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, T v[], size_t nv) { \
        return nvr ? error(c, "fmi3" #verb #name ": no " #name " variables exist") : fmi3OK;                   \
    }
#define NO_VARIABLES_OF(name, T) NO_VARIABLES(Get, name, fmi3##T) NO_VARIABLES(Set, name, const fmi3##T)
NO_VARIABLES_OF(Float32, Float32)
NO_VARIABLES_OF(Int8, Int8)
NO_VARIABLES_OF(UInt8, UInt8)
NO_VARIABLES_OF(Int16, Int16)
NO_VARIABLES_OF(UInt16, UInt16)
NO_VARIABLES_OF(Int32, Int32)
NO_VARIABLES_OF(UInt32, UInt32)
NO_VARIABLES_OF(Int64, Int64)
NO_VARIABLES_OF(UInt64, UInt64)
NO_VARIABLES_OF(Boolean, Boolean)
NO_VARIABLES_OF(String, String)

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, size_t sizes[], fmi3Binary v[],
                         size_t nv) {
    return nvr ? error(c, "fmi3GetBinary: no Binary variables exist") : fmi3OK;
}
fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const size_t sizes[],
                         const fmi3Binary v[], size_t nv) {
    return nvr ? error(c, "fmi3SetBinary: no Binary variables exist") : fmi3OK;
}
fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Clock v[]) {
    return nvr ? error(c, "fmi3GetClock: no clocks exist") : fmi3OK;
}
fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock v[]) {
    return nvr ? error(c, "fmi3SetClock: no clocks exist") : fmi3OK;
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference vr, size_t *n) {
    return error(c, "fmi3GetNumberOfVariableDependencies is not supported");
}
fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent, size_t elem_dependent[],
                                       fmi3ValueReference independents[], size_t elem_independents[],
                                       fmi3DependencyKind kinds[], size_t n) {
    return error(c, "fmi3GetVariableDependencies is not supported");
}

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *state) {
    Model *m = (Model *)c;
    Model *s = *state ? (Model *)*state : (Model *)malloc(sizeof(Model));
    if (!s) return fmi3Error;
    memcpy(s, m, sizeof(Model));
    s->instance_name = NULL;
    *state = s;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state) {
    Model *m = (Model *)c, *s = (Model *)state;
    memcpy(m->r, s->r, sizeof(m->r));
    memcpy(m->x, s->x, sizeof(m->x));
    m->time = s->time;
    m->initialized = s->initialized;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *state) {
    free(*state);
    *state = NULL;
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState s, size_t *size) {
    return error(c, "serialisation is not supported");
}
fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState s, fmi3Byte b[], size_t size) {
    return error(c, "serialisation is not supported");
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte b[], size_t size, fmi3FMUState *s) {
    return error(c, "serialisation is not supported");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nu,
                                        const fmi3ValueReference knowns[], size_t nk, const fmi3Float64 seed[],
                                        size_t n_seed, fmi3Float64 sensitivity[], size_t n_sens) {
#ifdef MODEL_DIRECTIONAL
    if (n_seed != nk || n_sens != nu)
        return error(c, "fmi3GetDirectionalDerivative: expected nSeed = nKnowns and nSensitivity = nUnknowns");
    if (model_directional((Model *)c, unknowns, nu, knowns, nk, seed, sensitivity))
        return error(c, "fmi3GetDirectionalDerivative: an unknown that is not an output, or a known not an input");
    return fmi3OK;
#else
    return error(c, "fmi3GetDirectionalDerivative: providesDirectionalDerivatives is false");
#endif
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nu,
                                    const fmi3ValueReference knowns[], size_t nk, const fmi3Float64 seed[],
                                    size_t n_seed, fmi3Float64 sensitivity[], size_t n_sens) {
    return error(c, "fmi3GetAdjointDerivative: providesAdjointDerivatives is false");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) { return error(c, "no structural parameters exist"); }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) { return error(c, "no structural parameters exist"); }

/* clocks: none */
fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 iv[],
                                  fmi3IntervalQualifier q[]) { return error(c, "no clocks exist"); }
fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
                                   fmi3UInt64 res[], fmi3IntervalQualifier q[]) { return error(c, "no clocks exist"); }
fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 shifts[]) {
    return error(c, "no clocks exist");
}
fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
                                fmi3UInt64 res[]) { return error(c, "no clocks exist"); }
fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 iv[]) {
    return error(c, "no clocks exist");
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                   const fmi3UInt64 counters[], const fmi3UInt64 res[]) {
    return error(c, "no clocks exist");
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 shifts[]) {
    return error(c, "no clocks exist");
}
fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3UInt64 counters[],
                                const fmi3UInt64 res[]) { return error(c, "no clocks exist"); }
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) { return error(c, "event mode is not supported"); }
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *need_update, fmi3Boolean *terminate,
                                    fmi3Boolean *nominals_changed, fmi3Boolean *values_changed,
                                    fmi3Boolean *next_defined, fmi3Float64 *next_time) {
    return error(c, "event mode is not supported");
}

/* model exchange: not provided (a co-simulation-only FMU still exports the symbols) */
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { return error(c, "model exchange is not supported"); }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean no_prior, fmi3Boolean *enter_event,
                                       fmi3Boolean *terminate) { return error(c, "model exchange is not supported"); }
fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) { return error(c, "model exchange is not supported"); }
fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t nx) {
    return error(c, "model exchange is not supported");
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 d[], size_t nx) {
    return error(c, "model exchange is not supported");
}
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 e[], size_t ni) {
    return error(c, "model exchange is not supported");
}
fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx) {
    return error(c, "model exchange is not supported");
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx) {
    return error(c, "model exchange is not supported");
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n) { *n = 0; return fmi3OK; }
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) { *n = 0; return fmi3OK; }

/* co-simulation */
fmi3Status fmi3EnterStepMode(fmi3Instance c) { return error(c, "event mode is not supported"); }
fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 orders[],
                                    fmi3Float64 v[], size_t nv) {
    return error(c, "fmi3GetOutputDerivatives: maxOutputDerivativeOrder is 0");
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_prior, fmi3Boolean *event_needed,
                      fmi3Boolean *terminate, fmi3Boolean *early_return, fmi3Float64 *last_time) {
    Model *m = (Model *)c;
    *event_needed = fmi3False;
    *terminate = fmi3False;
    *early_return = fmi3False;
    *last_time = m->time;
    if (!m->initialized) return error(c, "fmi3DoStep called before fmi3ExitInitializationMode");
    if (!(h > 0)) return error(c, "fmi3DoStep: expected a step size > 0");
    model_step(m, h);
    m->time = t + h;
    *last_time = m->time;
    return fmi3OK;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clock, fmi3Float64 t) {
    return error(c, "scheduled execution is not supported");
}
