/* P controller with its own sine reference, u = kp (a sin(w t) - y), as a native FMI 2.0
 * co-simulation FMU (direct feedthrough from y): the controller of the native 3-FMU loop that
 * `make bench` (case `native`) and the C executor's tests run with the C lag and saturation.
 * t is the FMU's own clock (the start time, then each step's end).
 *
 *   vr 0  kp  parameter  1      proportional gain
 *   vr 1  a   parameter  1      reference amplitude
 *   vr 2  w   parameter  rad/s  reference angular frequency
 *   vr 3  y   input             measured output
 *   vr 4  u   output            control signal
 */
#define N_REALS 5
#define N_STATES 1
enum { KP_, A_, W_, Y_, U_ };
static const double START[N_REALS] = {1.0, 1.0, 1.0, 0.0, 0.0};

#include "fmi2_cs.h"

static int model_init(Model *m, char *msg, size_t len) {
    if (!isfinite(m->r[KP_]) || !isfinite(m->r[A_]) || !isfinite(m->r[W_])) {
        snprintf(msg, len, "kp, a, w: expected finite values, got %g, %g, %g", m->r[KP_], m->r[A_], m->r[W_]);
        return 1;
    }
    return 0;
}

static void model_outputs(Model *m) { m->r[U_] = m->r[KP_] * (m->r[A_] * sin(m->r[W_] * m->time) - m->r[Y_]); }

static void model_step(Model *m, double h) {}
