/* The zero-order hold over one camera period: the held command's path checked inside V, the command
 * limit, and the safeguard that shortens a certified law's command until holding it is safe. */
#include <string.h>
#include "nav.h"

double nav_speed(const double *x)
{
    return sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5]);
}

int nav_hold_period(const nav_plant *plant, nav_inside_fn inside, void *ctx, const double *x, const double *u,
                    double T, int substeps, double *xs, double *path)
{
    double prev[2] = {x[1], x[2]};
    int in = 1;
    for (int s = 1; s <= substeps && in; ++s) {
        plant->hold(x, u, T * s / substeps, xs);
        in = inside(ctx, xs);
        if (path) {
            *path += hypot(xs[1] - prev[0], xs[2] - prev[1]);
            prev[0] = xs[1];
            prev[1] = xs[2];
        }
    }
    return in;
}

void nav_limit(double *u, double umax)
{
    double size = nav_norm(u, 3);
    if (umax > 0 && size > umax) for (int i = 0; i < 3; ++i) u[i] *= umax / size;
}

/* Whether the body, braking from x (second order) at a constant torque, stops inside V: within the
 * next period, or with the largest torque umax allowed; checked at `substeps` points of the
 * straight braking path. */
static int can_stop(const nav_hold_check *h, const double *x)
{
    double speed = nav_speed(x), v, xs[6] = {0};
    if (speed == 0) return 1;
    double reach = h->umax > 0 ? fmax(speed / (2 * h->umax), h->hold / 2) : h->hold / 2;  /* distance / speed */
    for (int s = 1; s <= h->substeps; ++s) {
        for (int i = 0; i < 3; ++i) xs[i] = x[i] + x[3 + i] * reach * s / h->substeps;
        if (!h->certificate(h->ctx, xs, &v) || (h->robust && !h->robust(h->ctx, xs))) return 0;
    }
    return 1;
}

/* Whether holding u from x0 for one period stays in V at every substep and ends with the
 * certificate at most v0 and (second order) able to stop in V. */
static int holds_safely(const nav_hold_check *h, const double *x0, const double *u, double v0)
{
    double xs[6], v = 0;
    for (int s = 1; s <= h->substeps; ++s) {
        h->plant->hold(x0, u, h->hold * s / h->substeps, xs);
        if (!h->certificate(h->ctx, xs, &v) || (h->robust && !h->robust(h->ctx, xs))) return 0;
    }
    return v <= v0 && (!h->second_order || can_stop(h, xs));
}

int nav_shorten_hold(const nav_hold_check *h, const double *x0, double *u)
{
    double v0, stop[3] = {0}, cand[3] = {0};
    if (h->second_order) for (int i = 0; i < 3; ++i) stop[i] = -x0[3 + i] / h->hold;
    if (!h->certificate(h->ctx, x0, &v0)) return 1;
    for (int j = 0; j < NAV_HOLD_HALVINGS; ++j) {
        double s = ldexp(1.0, -j);
        for (int i = 0; i < 3; ++i) cand[i] = s * u[i] + (1 - s) * stop[i];
        nav_limit(cand, h->umax);
        if (holds_safely(h, x0, cand, v0)) { memcpy(u, cand, sizeof cand); return 1; }
    }
    memcpy(u, stop, sizeof stop);         /* none held safely: stop (first order: stay where it is) */
    nav_limit(u, h->umax);
    return 0;
}
