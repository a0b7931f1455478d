/* How far a run is from its goal, and when it ends. */
#include "nav.h"

double nav_pose_error(const double *x, const double *goal_q, double scale)
{
    double d[3] = {remainder(x[0] - goal_q[0], 2 * M_PI), x[1] - goal_q[1], x[2] - goal_q[2]};
    return nav_scaled_norm(d, 3, scale);
}

int nav_verdict(const nav_limits *lim, double t, const double *x, long steps)
{
    if (nav_pose_error(x, lim->goal_q, lim->scale) <= lim->tol
        && (!lim->second_order || nav_scaled_norm(x + 3, 3, lim->scale) <= lim->tol))
        return NAV_END_CONVERGED;
    for (int i = 0; i < 6; ++i) if (!(fabs(x[i]) < lim->diverged_at)) return NAV_END_DIVERGED;
    if (t >= lim->t_max) return NAV_END_TIME_LIMIT;
    if (steps >= lim->max_steps) return NAV_END_STEP_LIMIT;
    return -1;
}
