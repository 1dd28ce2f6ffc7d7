/* y = cos(u) + b t with direct feedthrough from u, as a native FMI 2.0 co-simulation FMU: fed back
 * into its own input it makes the nonlinear algebraic loop u = cos(u) + b t of the loop tests
 * (issue 25), whose solution at b = 0 is the Dottie number 0.739085... t is the FMU's own clock.
 *
 *   vr 0  b  parameter  1/s  slope of the time term
 *   vr 1  u  input
 *   vr 2  y  output          cos(u) + b t
 */
#define N_REALS 3
#define N_STATES 1
enum { B_, U_, Y_ };
static const double START[N_REALS] = {0.0, 0.0, 0.0};

#include "fmi2_cs.h"

static int model_init(Model *m, char *msg, size_t len) { return 0; }

static void model_outputs(Model *m) { m->r[Y_] = cos(m->r[U_]) + m->r[B_] * m->time; }

static void model_step(Model *m, double h) {}
