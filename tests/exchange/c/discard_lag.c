/* The C lag of lag.c that refuses large steps: fmi2DoStep returns fmi2Discard, without stepping,
 * for a step longer than h_max that starts in [t_lo, t_hi) (the step-retry tests of issue 25).
 * The exact discretisation makes two half steps equal one whole step (input held), so a run that
 * retries with half steps keeps the analytic step response K (1 - exp(-t/T)).
 *
 *   vr 0  T   parameter s   time constant (> 0)     vr 3  u      input
 *   vr 1  K   parameter 1   static gain             vr 4  y      output (state x)
 *   vr 2  x0  parameter     initial output          vr 5  h_max  parameter s
 *   vr 6  t_lo parameter s                          vr 7  t_hi   parameter s
 */
#define N_REALS 8
#define N_STATES 1
enum { T_, K_, X0_, U_, Y_, H_MAX_, T_LO_, T_HI_ };
static const double START[N_REALS] = {1.0, 1.0, 0.0, 0.0, 0.0, 1e30, 0.0, 1e30};

#define CS_DISCARD(m, t, h) ((h) > (m)->r[H_MAX_] && (t) >= (m)->r[T_LO_] && (t) < (m)->r[T_HI_])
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
    double a = exp(-h / m->r[T_]);
    m->x[0] = m->x[0] * a + m->r[K_] * m->r[U_] * (1.0 - a);
}
