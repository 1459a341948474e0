/* The practical floor of row 1: the closed loop of pendulum-fmu (nonlinear cart-pole of docs/model.md,
 * LQR law u = -K (w - w_ref) evaluated at both RK2 stages, explicit midpoint rule), written as
 * plain C with the same arithmetic as src/physics (cartpole.rs `derivatives`, rk2.rs,
 * lqr.rs `GainSchedule::control`). benches/step.rs compiles it at run time with `cc -O2`. */
#include <math.h>

typedef struct {
    double M, m, l, I, g, c, b;
} plant_t;

static void derivatives(const plant_t *p, const double w[4], double force, double dw[4])
{
    const double x_dot = w[1], theta = w[2], theta_dot = w[3];
    const double m = p->m, l = p->l;
    const double j = p->I + m * l * l;
    const double s = p->M + m;
    const double sn = sin(theta), cs = cos(theta);
    const double ml = m * l;
    const double det = j * s - ml * ml * cs * cs;
    const double cart_side = force - p->b * x_dot + ml * theta_dot * theta_dot * sn;
    const double pole_side = ml * p->g * sn - p->c * theta_dot;
    dw[0] = x_dot;
    dw[1] = (j * cart_side - ml * cs * pole_side) / det;
    dw[2] = theta_dot;
    dw[3] = (s * pole_side - ml * cs * cart_side) / det;
}

static double control(const double k[4], const double w[4], const double w_ref[4])
{
    double sum = 0.0;
    for (int i = 0; i < 4; i++)
        sum += k[i] * (w[i] - w_ref[i]);
    return -sum;
}

/* n explicit-midpoint steps of h from w (in place). */
void closed_loop_run(const plant_t *p, const double k[4], const double w_ref[4], double h, long n,
                     double w[4])
{
    double slope[4], mid[4];
    for (long step = 0; step < n; step++) {
        derivatives(p, w, control(k, w, w_ref), slope);
        for (int i = 0; i < 4; i++)
            mid[i] = w[i] + 0.5 * h * slope[i];
        derivatives(p, mid, control(k, mid, w_ref), slope);
        for (int i = 0; i < 4; i++)
            w[i] += h * slope[i];
    }
}
