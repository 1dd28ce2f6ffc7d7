/* An integrator y = x, x' = u, as a native FMI 2.0 co-simulation FMU: exact over a step with its
 * input held (x += h u), so its error in a coupled run is the coupling error alone (the input
 * extrapolation tests of issue 25).
 *
 *   vr 0  x0  parameter  initial value
 *   vr 1  u   input
 *   vr 2  y   output     x (state only)
 */
#define N_REALS 3
#define N_STATES 1
enum { X0_, U_, Y_ };
static const double START[N_REALS] = {0.0, 0.0, 0.0};

#include "fmi2_cs.h"

static int model_init(Model *m, char *msg, size_t len) { m->x[0] = m->r[X0_]; return 0; }

static void model_outputs(Model *m) { m->r[Y_] = m->x[0]; }

static void model_step(Model *m, double h) { m->x[0] += h * m->r[U_]; }
