/* The zero-order hold over one camera period: the held command's path checked inside V, the command
 * limit, and the safeguard that shortens a certified law's command until holding it is safe. */
#include <string.h>
#include "nav.h"

double nav_speed(const nav_dims *d, const double *x)
{
    double s = 0;
    for (int i = 0; i < d->nq; ++i) s += x[d->nq + i] * x[d->nq + i];
    return sqrt(s);
}

double nav_step_length(const nav_dims *d, const double *a, const double *b)
{
    int t = d->nq - d->nt;
    if (d->nt == 2) return hypot(b[t] - a[t], b[t + 1] - a[t + 1]);
    double s = 0;
    for (int i = t; i < d->nq; ++i) s += (b[i] - a[i]) * (b[i] - a[i]);
    return sqrt(s);
}

int nav_hold_period(const nav_plant *plant, const nav_plant_params *params, const nav_dims *d, nav_inside_fn inside,
                    void *ctx, const double *x, const double *u, double T, int substeps, double *xs, double *path)
{
    double prev[NAV_MAX_Q];
    int in = 1;
    memcpy(prev, x, d->nq * sizeof *x);
    for (int s = 1; s <= substeps && in; ++s) {
        plant->hold(d, params, x, u, T * s / substeps, xs);
        in = inside(ctx, xs);
        if (path) {
            *path += nav_step_length(d, prev, xs);
            memcpy(prev, xs, d->nq * sizeof *xs);
        }
    }
    return in;
}

void nav_limit(double *u, int n, double umax)
{
    double size = nav_norm(u, n);
    if (umax > 0 && size > umax) for (int i = 0; i < n; ++i) u[i] *= umax / size;
}

/* Whether the state x is in V (and robustly, if asked). */
static int checked_inside(const nav_hold_check *h, const double *x)
{
    double v;
    int in = h->inside ? h->inside(h->ctx, x) : h->certificate(h->ctx, x, &v);
    return in && (!h->robust || h->robust(h->ctx, x));
}

/* Whether the body, braking from x (second order) at a constant torque, stops inside V: within the
 * next period, or with the largest torque umax allowed; checked at `substeps` points of the
 * straight braking path. */
static int can_stop(const nav_hold_check *h, const double *x)
{
    int n = h->dims->nq;
    double speed = nav_speed(h->dims, x), xs[NAV_MAX_X] = {0};
    if (speed == 0) return 1;
    double reach = h->umax > 0 ? fmax(speed / (2 * h->umax), h->hold / 2) : h->hold / 2;  /* distance / speed */
    for (int s = 1; s <= h->substeps; ++s) {
        for (int i = 0; i < n; ++i) xs[i] = x[i] + x[n + i] * reach * s / h->substeps;
        if (!checked_inside(h, xs)) return 0;
    }
    return 1;
}

/* Whether holding u from x0 for one period (h->reach periods) stays in V at every substep and ends with
 * the certificate at most v0 and (second order) able to stop in V. */
static int holds_safely(const nav_hold_check *h, const double *x0, const double *u, double v0)
{
    double xs[NAV_MAX_X], v = 0, span = h->hold * (h->reach > 1 ? h->reach : 1);
    for (int s = 1; s <= h->substeps; ++s) {
        h->plant->hold(h->dims, h->params, x0, u, span * s / h->substeps, xs);
        int in = s < h->substeps ? checked_inside(h, xs)                       /* the period's end: its value */
                                 : h->certificate(h->ctx, xs, &v) && (!h->robust || h->robust(h->ctx, xs));
        if (!in) return 0;
    }
    return v <= v0 && (!h->second_order || can_stop(h, xs));
}

int nav_shorten_hold(const nav_hold_check *h, const double *x0, double *u)
{
    int nq = h->dims->nq, nu = h->dims->nu;
    double v0, stop[NAV_MAX_U] = {0}, cand[NAV_MAX_U] = {0};
    if (h->second_order) for (int i = 0; i < nq; ++i) stop[i] = -x0[nq + i] / h->hold;   /* fully actuated */
    if (!h->certificate(h->ctx, x0, &v0)) return 1;
    for (int j = 0; j < NAV_HOLD_HALVINGS; ++j) {
        double s = ldexp(1.0, -j);
        for (int i = 0; i < nu; ++i) cand[i] = s * u[i] + (1 - s) * stop[i];
        nav_limit(cand, nu, h->umax);
        if (holds_safely(h, x0, cand, v0)) { memcpy(u, cand, nu * sizeof *cand); return 1; }
    }
    memcpy(u, stop, nu * sizeof *stop);   /* none held safely: stop (first order: stay where it is) */
    nav_limit(u, nu, h->umax);
    return 0;
}
