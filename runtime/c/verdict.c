/* How far a run is from its goal, and when it ends. */
#include "nav.h"

double nav_pose_error(const nav_dims *d, const double *x, const double *goal_q, double scale)
{
    double e[NAV_MAX_Q];
    for (int i = 0; i < d->nq; ++i)
        e[i] = nav_is_length(d, i) ? x[i] - goal_q[i] : remainder(x[i] - goal_q[i], 2 * M_PI);
    return nav_scaled_norm(d, e, d->nq, scale);
}

int nav_verdict(const nav_limits *lim, double t, const double *x, long steps)
{
    const nav_dims *d = lim->dims;
    if (nav_pose_error(d, x, lim->goal_q, lim->scale) <= lim->tol
        && (!lim->second_order || nav_scaled_norm(d, x + d->nq, d->nq, lim->scale) <= lim->tol))
        return NAV_END_CONVERGED;
    for (int i = 0; i < 2 * d->nq; ++i) if (!(fabs(x[i]) < lim->diverged_at)) return NAV_END_DIVERGED;
    if (t >= lim->t_max) return NAV_END_TIME_LIMIT;
    if (steps >= lim->max_steps) return NAV_END_STEP_LIMIT;
    return -1;
}
