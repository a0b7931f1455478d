/* The plants, one pair of functions each: the continuous flow dx/dt under a command, and the
 * exact motion with the command held (zero-order hold).  The table NAV_PLANTS follows the
 * order of PLANTS in navservo/registry.py (NAV_PLANT_LIST). */
#include <string.h>
#include "nav.h"

/* qdot = u: the kinematic plant of eq. 17 (the velocity part of x stays zero).  Fully actuated: nu = nq. */
static void plant_first_order_flow(const nav_dims *d, const nav_plant_params *p, const double *x, const double *u,
                                   double *dx)
{
    (void)p, (void)x;
    for (int i = 0; i < d->nq; ++i) { dx[i] = u[i]; dx[d->nq + i] = 0; }
}

static void plant_first_order_hold(const nav_dims *d, const nav_plant_params *p, const double *x, const double *u,
                                   double tau, double *xs)
{
    (void)p;
    for (int i = 0; i < d->nq; ++i) { xs[i] = x[i] + tau * u[i]; xs[d->nq + i] = 0; }
}

/* qddot = tau: the second-order (fully actuated, unit-mass) plant. */
static void plant_second_order_flow(const nav_dims *d, const nav_plant_params *p, const double *x, const double *u,
                                    double *dx)
{
    (void)p;
    for (int i = 0; i < d->nq; ++i) { dx[i] = x[d->nq + i]; dx[d->nq + i] = u[i]; }
}

static void plant_second_order_hold(const nav_dims *d, const nav_plant_params *p, const double *x, const double *u,
                                    double tau, double *xs)
{
    (void)p;
    int n = d->nq;
    for (int i = 0; i < n; ++i) {
        xs[i] = x[i] + tau * x[n + i] + 0.5 * tau * tau * u[i];
        xs[n + i] = x[n + i] + tau * u[i];
    }
}

/* The generated field and held arc, by camera kind (registry.VIEWS). */
static const nav_fn UNICYCLE_FIELD[NAV_N_VIEW] = {navservo_unicycle_onboard, navservo_unicycle_fixed};
static const nav_fn UNICYCLE_HOLD[NAV_N_VIEW] = {navservo_unicycle_hold_onboard, navservo_unicycle_hold_fixed};
static const nav_fn UNICYCLE_POSTURE[NAV_N_VIEW] = {navservo_unicycle_posture_onboard,
                                                    navservo_unicycle_posture_fixed};

const nav_dims NAV_UNICYCLE = NAV_DIMS(3, 2, 2);

void nav_unicycle_field(const nav_plant_params *p, const double *q, double *B)
{
    nav_work work;
    nav_call(&work, UNICYCLE_FIELD[p->camera], q, p->geometry, p->mount, B, NULL, NULL, NULL);
}

void nav_unicycle_posture(const nav_plant_params *p, const double *q, const double *goal_q, double *posture,
                          double *J)
{
    nav_work work;
    double mg[6] = {p->mount[0], p->mount[1], p->mount[2], goal_q[0], goal_q[1], goal_q[2]}, Jw[9];
    nav_call(&work, UNICYCLE_POSTURE[p->camera], q, p->geometry, mg, posture, J ? J : Jw, NULL, NULL);
}

/* q' = B(q) (v, omega): a differential-drive base (first order: the velocity part of x stays zero). */
static void plant_unicycle_flow(const nav_dims *d, const nav_plant_params *p, const double *x, const double *u,
                                double *dx)
{
    double B[6];
    nav_unicycle_field(p, x, B);
    for (int i = 0; i < d->nq; ++i) { dx[i] = B[2 * i] * u[0] + B[2 * i + 1] * u[1]; dx[d->nq + i] = 0; }
}

/* The arc the base runs with (v, omega) held (the generated navservo_unicycle_hold_onboard or _fixed). */
static void plant_unicycle_hold(const nav_dims *d, const nav_plant_params *p, const double *x, const double *u,
                                double tau, double *xs)
{
    nav_work work;
    double held[6] = {p->mount[0], p->mount[1], p->mount[2], u[0], u[1], tau};
    nav_call(&work, UNICYCLE_HOLD[p->camera], x, p->geometry, held, xs, NULL, NULL, NULL);
    for (int i = 0; i < d->nq; ++i) xs[d->nq + i] = 0;
}

/* The second-order base: unit mass, rotational inertia p->inertia, driven by u = (force, torque); its state is
 * x = (q, v, omega, 0) and q' = B(q) (v, omega), v' = force, omega' = torque / inertia. */
static void plant_unicycle_second_order_flow(const nav_dims *d, const nav_plant_params *p, const double *x,
                                             const double *u, double *dx)
{
    double B[6];
    nav_unicycle_field(p, x, B);
    for (int i = 0; i < d->nq; ++i) dx[i] = B[2 * i] * x[d->nq] + B[2 * i + 1] * x[d->nq + 1];
    dx[d->nq] = u[0];
    dx[d->nq + 1] = u[1] / p->inertia;
    dx[d->nq + 2] = 0;
}

/* Its motion with (force, torque) held has no closed form: RK4 over NAV_BASE_HOLD_STEPS steps of the flow. */
#define NAV_BASE_HOLD_STEPS 64
static void plant_unicycle_second_order_hold(const nav_dims *d, const nav_plant_params *p, const double *x,
                                             const double *u, double tau, double *xs)
{
    int n = 2 * d->nq;
    double k[4][NAV_MAX_X], y[NAV_MAX_X], h = tau / NAV_BASE_HOLD_STEPS;
    memcpy(xs, x, n * sizeof *x);
    for (int s = 0; s < NAV_BASE_HOLD_STEPS; ++s) {
        plant_unicycle_second_order_flow(d, p, xs, u, k[0]);
        for (int i = 0; i < n; ++i) y[i] = xs[i] + 0.5 * h * k[0][i];
        plant_unicycle_second_order_flow(d, p, y, u, k[1]);
        for (int i = 0; i < n; ++i) y[i] = xs[i] + 0.5 * h * k[1][i];
        plant_unicycle_second_order_flow(d, p, y, u, k[2]);
        for (int i = 0; i < n; ++i) y[i] = xs[i] + h * k[2][i];
        plant_unicycle_second_order_flow(d, p, y, u, k[3]);
        for (int i = 0; i < n; ++i) xs[i] += h / 6 * (k[0][i] + 2 * k[1][i] + 2 * k[2][i] + k[3][i]);
    }
}

#define NAV_PLANT_ENTRY(name) {plant_##name##_flow, plant_##name##_hold},
const nav_plant NAV_PLANTS[NAV_N_PLANT] = {NAV_PLANT_LIST(NAV_PLANT_ENTRY)};
