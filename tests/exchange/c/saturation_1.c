/* Scalar saturation y = clip(u, lower, upper), delta = y - u (direct feedthrough from u), as a
 * native FMI 2.0 co-simulation FMU: the stand-in for a third-party export of `saturation_1`.
 *
 *   vr 0  lower[1]  parameter  lower limit
 *   vr 1  upper[1]  parameter  upper limit
 *   vr 2  u         input      signal to saturate
 *   vr 3  y         output     clip(u, lower, upper)
 *   vr 4  delta     output     y - u
 */
#define N_REALS 5
#define N_STATES 1
enum { LO_, UP_, U_, Y_, D_ };
static const double START[N_REALS] = {-1e30, 1e30, 0.0, 0.0, 0.0};

#include "fmi2_cs.h"

static int model_init(Model *m, char *msg, size_t len) {
    if (!(m->r[LO_] <= m->r[UP_])) {
        snprintf(msg, len, "lower > upper for element(s) [1]: expected lower <= upper, got %g > %g",
                 m->r[LO_], m->r[UP_]);
        return 1;
    }
    return 0;
}

static void model_outputs(Model *m) {
    double u = m->r[U_], y = u < m->r[LO_] ? m->r[LO_] : u; /* numpy.clip: min(max(u, lo), up) */
    y = y > m->r[UP_] ? m->r[UP_] : y;
    m->r[Y_] = y;
    m->r[D_] = y - u;
}

static void model_step(Model *m, double h) {}
