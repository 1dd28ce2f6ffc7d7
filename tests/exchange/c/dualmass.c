/* One half of a dual mass oscillator as an FMI 2.0 model-exchange FMU (issue 25, the coupled
 * model-exchange case OMSimulator tests): -DMASS1 builds mass 1, on a spring k1 to the ground and
 * pushed by the coupling force F; -DMASS2 builds mass 2 and the coupling spring k2 / damper d2,
 * whose force on mass 1 it outputs. All values live in v[] by value reference:
 *
 *   MASS1: 0 x1, 1 v1 (states, outputs)  2 der(x1)  3 der(v1)  4 F (input)  5 m1  6 k1
 *   MASS2: 0 x2, 1 v2 (states, locals)   2 der(x2)  3 der(v2)  4 x1  5 v1 (inputs)  6 F (output)
 *          7 m2  8 k2  9 d2  10 Fext (input: an external force on mass 2)
 *
 * dx1 = v1, dv1 = (F - k1 x1) / m1;  F = k2 (x2 - x1) + d2 (v2 - v1);  dx2 = v2, dv2 = (Fext - F) / m2.
 *
 * -DWALL (with MASS1) adds a wall at x1 = -0.05 m: one event indicator z = x1 + 0.05, and at a
 * crossing with v1 < 0 the event iteration reinitialises v1 to -0.8 v1 (a bounce).
 *
 * -DPULSE (with MASS2) adds a pulse train on mass 2, switched by TIME events: a discrete force
 * 11 Fpulse (local) that toggles between 0 and 14 amplitude at t = 12 t_first + k 13 period
 * (k = 0, 1, ...), the next one announced by every event iteration (nextEventTime);
 * dv2 = (Fext + Fpulse - F) / m2.
 */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define NV 15

typedef struct {
    double v[NV];
    double t;
    int k;          /* PULSE: the switches done */
} M;

static void compute(M *m)
{
    double *v = m->v;
#ifdef MASS1
    v[2] = v[1];
    v[3] = (v[4] - v[6] * v[0]) / v[5];
#else
    v[6] = v[8] * (v[0] - v[4]) + v[9] * (v[1] - v[5]);
    v[2] = v[1];
    v[3] = (v[10] + v[11] - v[6]) / v[7];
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
#ifdef MASS1
    m->v[0] = 0.1; m->v[5] = 1.0; m->v[6] = 10.0;
#else
    m->v[7] = 1.0; m->v[8] = 100.0; m->v[9] = 1.0;
    m->v[12] = 0.3037; m->v[13] = 0.7071; m->v[14] = 0.5;
#endif
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean stop_defined, fmi2Real stop) { ((M *)c)->t = t0; return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real v[])
{
    M *m = (M *)c;
    compute(m);
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= NV)
            return fmi2Error;
        v[i] = m->v[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real v[])
{
    M *m = (M *)c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= NV)
            return fmi2Error;
        m->v[vr[i]] = v[i];
    }
    return fmi2OK;
}

#define NONE { return nvr ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer v[]) NONE
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean v[]) NONE
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String v[]) NONE
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer v[]) NONE
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean v[]) NONE
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String v[]) NONE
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
#define WALL_X (-0.05)
#define WALL_E 0.8

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e)
{
    memset(e, 0, sizeof(*e));
#ifdef PULSE
    {
        M *m = (M *)c;
        double next = m->v[12] + m->k * m->v[13];
        if (m->t >= next - 1e-12 * (1.0 + next)) {      /* the time event is due */
            m->k++;
            m->v[11] = (m->k % 2) ? m->v[14] : 0.0;
            next = m->v[12] + m->k * m->v[13];
        }
        e->nextEventTimeDefined = fmi2True;
        e->nextEventTime = next;
    }
#endif
#ifdef WALL
    M *m = (M *)c;
    if (m->v[0] - WALL_X <= 1e-9 && m->v[1] < 0) {
        m->v[1] = -WALL_E * m->v[1];
        e->valuesOfContinuousStatesChanged = fmi2True;
    }
#endif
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
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    ((M *)c)->v[0] = x[0];
    ((M *)c)->v[1] = x[1];
    return fmi2OK;
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real d[], size_t nx)
{
    compute((M *)c);
    d[0] = ((M *)c)->v[2];
    d[1] = ((M *)c)->v[3];
    return fmi2OK;
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz)
{
#ifdef WALL
    z[0] = ((M *)c)->v[0] - WALL_X;
#endif
    return fmi2OK;
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    x[0] = ((M *)c)->v[0];
    x[1] = ((M *)c)->v[1];
    return fmi2OK;
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    x[0] = x[1] = 1.0;
    return fmi2OK;
}
