/* Three-axis proportional speed controller F = K (v_ref - v) (direct feedthrough from v): the
 * "thruster controller" of the OSP test system, built as an FMI 2.0 or FMI 1.0 FMU.
 *
 *   vr 0  K          parameter  N.s/m  gain
 *   vr 1-3  v_ref[1..3]  parameter  m/s  speed set-point
 *   vr 4-6  v[1..3]  input      m/s    measured velocity (an OSP LinearVelocity group)
 *   vr 7-9  F[1..3]  output     N      commanded force (an OSP Force group)
 */
#define N_REALS 10
#define N_STATES 1
enum { K_, R1_, R2_, R3_, V1_, V2_, V3_, F1_, F2_, F3_ };
static const double START[N_REALS] = {50.0, 1.0, -0.5, 0.25, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};

#ifndef FMI_SHELL
#define FMI_SHELL "fmi2_cs.h"
#endif
#include FMI_SHELL

static int model_init(Model *m, char *msg, size_t len) { return 0; }

static void model_outputs(Model *m) {
    for (int i = 0; i < 3; i++) m->r[F1_ + i] = m->r[K_] * (m->r[R1_ + i] - m->r[V1_ + i]);
}

static void model_step(Model *m, double h) { }
