/* The integrator: one explicit step (Dormand-Prince 5(4)) and one stiff step (ROS2), each
 * behind a right-hand side, with the error norm and the step-size rule they share.  The
 * loops (simulate.c, camera_loop.c) decide what to accept: a stage outside V is reported by
 * the right-hand side and rejected here. */
#include <string.h>
#include "nav.h"

static const double DP_A[7][6] = {
    {0}, {1.0 / 5},
    {3.0 / 40, 9.0 / 40},
    {44.0 / 45, -56.0 / 15, 32.0 / 9},
    {19372.0 / 6561, -25360.0 / 2187, 64448.0 / 6561, -212.0 / 729},
    {9017.0 / 3168, -355.0 / 33, 46732.0 / 5247, 49.0 / 176, -5103.0 / 18656},
    {35.0 / 384, 0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84},
};
static const double DP_E[7] = {71.0 / 57600, 0, -71.0 / 16695, 71.0 / 1920, -17253.0 / 339200, 22.0 / 525, -1.0 / 40};

int nav_dopri5_step(nav_rhs_fn f, void *ctx, const nav_dims *d, int n, const double *x, double k[7][NAV_MAX_X],
                    double h, double atol, double rtol, double scale, double *xn, double *err, double *stiffness)
{
    double xs[NAV_MAX_X] = {0}, x6[NAV_MAX_X] = {0}, e[NAV_MAX_X] = {0};
    for (int s = 1; s < 7; ++s) {
        for (int i = 0; i < n; ++i) {
            double acc = 0;
            for (int j = 0; j < s; ++j) acc += DP_A[s][j] * k[j][i];
            xs[i] = x[i] + h * acc;
        }
        if (s == 5) memcpy(x6, xs, sizeof xs);
        int code = f(ctx, xs, k[s]);
        if (code) return code;
    }
    if (stiffness) {     /* h |lambda| from the last two stages, both at t + h (Hairer & Wanner, IV.2) */
        double dk = 0, dx = 0;
        for (int i = 0; i < n; ++i) {
            dk += (k[6][i] - k[5][i]) * (k[6][i] - k[5][i]);
            dx += (xs[i] - x6[i]) * (xs[i] - x6[i]);
        }
        *stiffness = dx > 0 ? h * sqrt(dk / dx) : 0;
    }
    memcpy(xn, xs, sizeof xs);                           /* stage 7 is the 5th-order solution (FSAL) */
    for (int i = 0; i < n; ++i) {
        double acc = 0;
        for (int j = 0; j < 7; ++j) acc += DP_E[j] * k[j][i];
        e[i] = h * acc;
    }
    *err = nav_error_norm(d, n, x, xn, e, atol, rtol, scale);
    return 0;
}

int nav_ros2_step(nav_rhs_fn f, nav_rhs_fn f_end, nav_solve_fn solve, void *ctx, int n, const double *x,
                  const double *f0, double h, double *xn, double *fn, double *est)
{
    const double gamma = 1 + 1 / sqrt(2.0);
    double k1[NAV_MAX_X], k2[NAV_MAX_X], r[NAV_MAX_X], x1[NAV_MAX_X] = {0}, f1[NAV_MAX_X] = {0};
    solve(ctx, gamma * h, f0, k1);
    for (int i = 0; i < n; ++i) x1[i] = x[i] + h * k1[i];
    int code = f(ctx, x1, f1);
    if (code) return code;
    for (int i = 0; i < n; ++i) r[i] = f1[i] - 2 * k1[i];
    solve(ctx, gamma * h, r, k2);
    for (int i = 0; i < NAV_MAX_X; ++i) xn[i] = i < n ? x[i] + h * (1.5 * k1[i] + 0.5 * k2[i]) : 0;
    for (int i = 0; i < n; ++i) est[i] = 0.5 * h * (k1[i] + k2[i]);
    return f_end(ctx, xn, fn);
}

double nav_error_norm(const nav_dims *d, int n, const double *x, const double *xn, const double *e, double atol,
                      double rtol, double scale)
{
    double err = 0;
    for (int i = 0; i < n; ++i) {
        double a = nav_is_length(d, i) ? atol * scale : atol;   /* lengths and their rates in body lengths */
        err = fmax(err, fabs(e[i]) / (a + rtol * fmax(fabs(x[i]), fabs(xn[i]))));
    }
    return err;
}

double nav_grow(double err, double order)
{
    return err > 0 ? fmin(5.0, nav_shrink(err, order)) : 5.0;
}

double nav_shrink(double err, double order)
{
    return fmax(0.2, 0.9 * pow(err, -1 / order));
}
