/* The plants, one pair of functions each: the continuous flow dx/dt under a command, and the
 * exact motion with the command held (zero-order hold).  The table NAV_PLANTS follows the
 * order of PLANTS in navservo/registry.py (NAV_PLANT_LIST). */
#include "nav.h"

/* qdot = u: the kinematic plant of eq. 17 (the velocity part of x stays zero).  Fully actuated: nu = nq. */
static void plant_first_order_flow(const nav_dims *d, const double *x, const double *u, double *dx)
{
    (void)x;
    for (int i = 0; i < d->nq; ++i) { dx[i] = u[i]; dx[d->nq + i] = 0; }
}

static void plant_first_order_hold(const nav_dims *d, const double *x, const double *u, double tau, double *xs)
{
    for (int i = 0; i < d->nq; ++i) { xs[i] = x[i] + tau * u[i]; xs[d->nq + i] = 0; }
}

/* qddot = tau: the second-order (fully actuated, unit-mass) plant. */
static void plant_second_order_flow(const nav_dims *d, const double *x, const double *u, double *dx)
{
    for (int i = 0; i < d->nq; ++i) { dx[i] = x[d->nq + i]; dx[d->nq + i] = u[i]; }
}

static void plant_second_order_hold(const nav_dims *d, const double *x, const double *u, double tau, double *xs)
{
    int n = d->nq;
    for (int i = 0; i < n; ++i) {
        xs[i] = x[i] + tau * x[n + i] + 0.5 * tau * tau * u[i];
        xs[n + i] = x[n + i] + tau * u[i];
    }
}

#define NAV_PLANT_ENTRY(name) {plant_##name##_flow, plant_##name##_hold},
const nav_plant NAV_PLANTS[NAV_N_PLANT] = {NAV_PLANT_LIST(NAV_PLANT_ENTRY)};
