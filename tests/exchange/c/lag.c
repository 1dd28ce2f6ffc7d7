/* First-order lag T y' = -y + K u, y = x (state only, no feedthrough), as a native FMI 2.0
 * co-simulation FMU: the stand-in for a Modelica/Simulink export of our `lag` block.
 *
 * Same interface as components/generic/linear.py:Lag (names, value references, units), and the
 * same exact zero-order-hold discretisation x+ = x a + K u (1 - a), a = exp(-h/T), written with
 * the same operation order so both round alike.
 *
 *   vr 0  T   parameter  s   time constant (> 0)
 *   vr 1  K   parameter  1   static gain
 *   vr 2  x0  parameter      initial output
 *   vr 3  u   input          input signal
 *   vr 4  y   output         lag output (state x)
 */
#define N_REALS 5
#define N_STATES 1
enum { T_, K_, X0_, U_, Y_ };
static const double START[N_REALS] = {1.0, 1.0, 0.0, 0.0, 0.0};

#ifndef FMI_SHELL
#define FMI_SHELL "fmi2_cs.h"   /* -DFMI_SHELL='"fmi1_cs.h"' builds it as FMI 1.0 */
#endif
#include FMI_SHELL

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
