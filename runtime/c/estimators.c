/* The camera loop's pose estimators, one function each: the pose q^ a law acts on, from the
 * measured image zm and the law's model.  The table follows ESTIMATORS in navservo/registry.py. */
#include "camera_loop.h"

/* The single-frame estimate: the closed-form inverse c^-1 of the model (NaN outside I). */
static int estimate_frame(nav_loop_ctx *c, const double *zm, double *qh)
{
    nav_call(&c->work, navservo_pose_from_image, zm, c->p->model, NULL, qh, NULL, NULL, NULL);
    return isfinite(qh[0]) && isfinite(qh[1]) && isfinite(qh[2]) ? NAV_LAW_OK : NAV_LAW_UNUSABLE;
}

#define NAV_ESTIMATOR_ENTRY(name) estimate_##name,
const nav_estimator_fn NAV_ESTIMATORS[NAV_N_ESTIMATOR] = {NAV_ESTIMATOR_LIST(NAV_ESTIMATOR_ENTRY)};
