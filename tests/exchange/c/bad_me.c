/* A misbehaving FMI 2.0 model-exchange FMU for the master's model-exchange guards (issue 24). One
 * continuous state x with dx/dt = m (m = +1 or -1, a discrete mode) and one event indicator; the
 * compile-time switch picks the fault:
 *
 *   -DBAD_STORM      a state-event storm: z = x - 0.5, and every event reverses m and puts x 1e-6
 *                    back across 0.5, so from t = 0.5 s a crossing follows every microsecond (a
 *                    relay that chatters)
 *   -DBAD_NAN_DER    dx/dt is NaN from t = t_bad on
 *   -DBAD_NAN_Z      the event indicator is NaN from t = t_bad on (z = 10 - x before)
 *
 *   vr 0  x      output, state     vr 1  der(x)     vr 2  t_bad  parameter [s] (default 0.5)
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

typedef struct {
    double x, t, t_bad, m;
    const fmi2CallbackFunctions *cb;
    char *name;
} M;

static double der(const M *m)
{
#ifdef BAD_NAN_DER
    if (m->t >= m->t_bad)
        return NAN;
#endif
    return m->m;
}

static double indicator(const M *m)
{
#ifdef BAD_STORM
    return m->x - 0.5;
#elif defined(BAD_NAN_Z)
    return m->t >= m->t_bad ? NAN : 10.0 - m->x;
#else
    return 10.0 - m->x;
#endif
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) { return fmi2OK; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging_on)
{
    if (type != fmi2ModelExchange)
        return NULL;
    M *m = (M *)calloc(1, sizeof(M));
    if (!m)
        return NULL;
    m->cb = cb;
    m->name = strdup(name ? name : "");
    m->t_bad = 0.5;
    m->m = 1.0;
    return m;
}

void fmi2FreeInstance(fmi2Component c)
{
    M *m = (M *)c;
    if (m) {
        free(m->name);
        free(m);
    }
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean stop_defined, fmi2Real stop) { ((M *)c)->t = t0; return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real v[])
{
    M *m = (M *)c;
    for (size_t i = 0; i < nvr; i++)
        v[i] = vr[i] == 0 ? m->x : vr[i] == 1 ? der(m) : vr[i] == 2 ? m->t_bad : 0.0;
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real v[])
{
    M *m = (M *)c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == 2)
            m->t_bad = v[i];
        else if (vr[i] == 0)
            m->x = v[i];
    }
    return fmi2OK;
}

#define NONE(T) { return nvr ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer v[]) NONE(int)
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean v[]) NONE(int)
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String v[]) NONE(int)
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer v[]) NONE(int)
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean v[]) NONE(int)
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String v[]) NONE(int)
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[])
{
    return fmi2Error;
}

fmi2Status fmi2EnterEventMode(fmi2Component c) { return fmi2OK; }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e)
{
    M *m = (M *)c;
    e->valuesOfContinuousStatesChanged = fmi2False;
#ifdef BAD_STORM
    if (fabs(m->x - 0.5) < 1e-3) {     /* at a crossing (not the initial event iteration) */
        m->m = -m->m;                  /* back towards 0.5, from 1 us away: it crosses again at once */
        m->x = 0.5 - m->m * 1e-6;
        e->valuesOfContinuousStatesChanged = fmi2True;
    }
#endif
    e->newDiscreteStatesNeeded = fmi2False;
    e->terminateSimulation = fmi2False;
    e->nominalsOfContinuousStatesChanged = fmi2False;
    e->nextEventTimeDefined = fmi2False;
    e->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean no_set_prior, fmi2Boolean *enter, fmi2Boolean *term)
{
    *enter = fmi2False;
    *term = fmi2False;
    return fmi2OK;
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { ((M *)c)->t = t; return fmi2OK; }
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) { ((M *)c)->x = x[0]; return fmi2OK; }
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real d[], size_t nx) { d[0] = der((M *)c); return fmi2OK; }
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) { z[0] = indicator((M *)c); return fmi2OK; }
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) { x[0] = ((M *)c)->x; return fmi2OK; }
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) { x[0] = 1.0; return fmi2OK; }
