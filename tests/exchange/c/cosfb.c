/* y = cos(u) + b t with direct feedthrough from u, as a native FMI 2.0 co-simulation FMU: fed back
 * into its own input it makes the nonlinear algebraic loop u = cos(u) + b t of the loop tests
 * (issue 25), whose solution at b = 0 is the Dottie number 0.739085... t is the FMU's own clock.
 *
 *   vr 0  b  parameter  1/s  slope of the time term
 *   vr 1  u  input
 *   vr 2  y  output          cos(u) + b t
 *
 * fmi2GetDirectionalDerivative gives dy/du = -sin(u) (the XML says so where the test wants it),
 * times DERIVATIVE_SCALE (default 1; another value makes a deliberately wrong derivative).
 * Built with -DFMI_SHELL='"fmi3_cs.h"' it is an FMI 3.0 FMU (fmi3GetDirectionalDerivative), where
 * value reference 3 is time.
 */
#define N_REALS 3
#define N_STATES 1
enum { B_, U_, Y_ };
static const double START[N_REALS] = {0.0, 0.0, 0.0};

#ifndef DERIVATIVE_SCALE
#define DERIVATIVE_SCALE 1.0
#endif
#ifndef FMI_SHELL
#define FMI_SHELL "fmi2_cs.h"
#endif
#define MODEL_DIRECTIONAL 1
#include FMI_SHELL

static int model_init(Model *m, char *msg, size_t len) { return 0; }

static void model_outputs(Model *m) { m->r[Y_] = cos(m->r[U_]) + m->r[B_] * m->time; }

static void model_step(Model *m, double h) {}

static int model_directional(Model *m, const unsigned int *unknowns, size_t nu, const unsigned int *knowns,
                             size_t nk, const double *dv, double *dz) {
    for (size_t i = 0; i < nu; i++) {
        if (unknowns[i] != Y_) return 1;
        dz[i] = 0.0;
        for (size_t j = 0; j < nk; j++)
            if (knowns[j] == U_) dz[i] += -DERIVATIVE_SCALE * sin(m->r[U_]) * dv[j];
    }
    return 0;
}
