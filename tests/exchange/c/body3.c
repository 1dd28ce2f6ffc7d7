/* Three-axis mass-damper m v' = -d v + F (per axis), v state-only: the "vessel body" of the
 * OSP test system, built as an FMI 1.0 FMU (-DFMI_SHELL="fmi1_cs.h") or FMI 2.0.
 *
 * Exact zero-order-hold step over h with F held: v+ = v a + (F/d)(1 - a), a = exp(-h d/m).
 *
 *   vr 0  m        parameter  kg     mass (> 0)
 *   vr 1  d        parameter  N.s/m  linear damping (> 0)
 *   vr 2-4  F[1..3]  input    N      force (an OSP Force group)
 *   vr 5-7  v[1..3]  output   m/s    velocity (an OSP LinearVelocity group)
 */
#define N_REALS 8
#define N_STATES 3
enum { M_, D_, F1_, F2_, F3_, V1_, V2_, V3_ };
static const double START[N_REALS] = {100.0, 20.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};

#ifndef FMI_SHELL
#define FMI_SHELL "fmi2_cs.h"
#endif
#include FMI_SHELL

static int model_init(Model *m, char *msg, size_t len) {
    if (!(m->r[M_] > 0 && m->r[D_] > 0)) {
        snprintf(msg, len, "m, d: expected a mass and a damping > 0, got m = %g, d = %g", m->r[M_], m->r[D_]);
        return 1;
    }
    for (int i = 0; i < 3; i++) m->x[i] = 0.0;
    return 0;
}

static void model_outputs(Model *m) {
    for (int i = 0; i < 3; i++) m->r[V1_ + i] = m->x[i];
}

static void model_step(Model *m, double h) {
    double a = exp(-h * m->r[D_] / m->r[M_]);
    for (int i = 0; i < 3; i++)
        m->x[i] = m->x[i] * a + (m->r[F1_ + i] / m->r[D_]) * (1.0 - a);
}
