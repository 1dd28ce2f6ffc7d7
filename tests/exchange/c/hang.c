/* The C lag of lag.c that hangs: from the first step starting at or after t_hang, fmi2DoStep never
 * returns (it sleeps in a loop, in native code, as a deadlocked or endless export would). For the
 * master's --timeout watchdog.
 *
 *   vr 0  T       parameter  s   time constant (> 0)
 *   vr 1  K       parameter  1   static gain
 *   vr 2  x0      parameter      initial output
 *   vr 3  u       input          input signal
 *   vr 4  y       output         lag output (state x)
 *   vr 5  t_hang  parameter  s   time from which doStep hangs
 */
#define N_REALS 6
#define N_STATES 1
enum { T_, K_, X0_, U_, Y_, T_HANG_ };
static const double START[N_REALS] = {1.0, 1.0, 0.0, 0.0, 0.0, 1.0};

#include <time.h>

#include "fmi2_cs.h"

static int model_init(Model *m, char *msg, size_t len) {
    m->x[0] = m->r[X0_];
    if (!(m->r[T_] > 0 && isfinite(m->r[T_]))) {
        snprintf(msg, len, "T: expected a finite time constant > 0 s, got %g", m->r[T_]);
        return 1;
    }
    return 0;
}

static void model_outputs(Model *m) { m->r[Y_] = m->x[0]; }

static void model_step(Model *m, double h) {
    if (m->time >= m->r[T_HANG_]) {
        struct timespec nap = {0, 50000000};   /* 50 ms, for ever */
        for (;;)
            nanosleep(&nap, NULL);
    }
    double a = exp(-h / m->r[T_]);
    m->x[0] = m->x[0] * a + m->r[K_] * m->r[U_] * (1.0 - a);
}
