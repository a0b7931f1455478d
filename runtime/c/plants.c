/* The plants, one pair of functions each: the continuous flow dx/dt under a command, and the
 * exact motion with the command held (zero-order hold).  The table NAV_PLANTS follows the
 * order of PLANTS in navservo/registry.py (NAV_PLANT_LIST). */
#include "nav.h"

/* qdot = u: the kinematic plant of eq. 17 (the velocity part of x stays zero). */
static void plant_first_order_flow(const double *x, const double *u, double *dx)
{
    (void)x;
    for (int i = 0; i < 3; ++i) { dx[i] = u[i]; dx[3 + i] = 0; }
}

static void plant_first_order_hold(const double *x, const double *u, double tau, double *xs)
{
    for (int i = 0; i < 3; ++i) { xs[i] = x[i] + tau * u[i]; xs[3 + i] = 0; }
}

/* qddot = tau: the second-order (fully actuated, unit-mass) plant. */
static void plant_second_order_flow(const double *x, const double *u, double *dx)
{
    for (int i = 0; i < 3; ++i) { dx[i] = x[3 + i]; dx[3 + i] = u[i]; }
}

static void plant_second_order_hold(const double *x, const double *u, double tau, double *xs)
{
    for (int i = 0; i < 3; ++i) {
        xs[i] = x[i] + tau * x[3 + i] + 0.5 * tau * tau * u[i];
        xs[3 + i] = x[3 + i] + tau * u[i];
    }
}

#define NAV_PLANT_ENTRY(name) {plant_##name##_flow, plant_##name##_hold},
const nav_plant NAV_PLANTS[NAV_N_PLANT] = {NAV_PLANT_LIST(NAV_PLANT_ENTRY)};
