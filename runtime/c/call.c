/* Calling the generated functions (CasADi's convention) from the hand-written C. */
#include <string.h>
#include "nav.h"

nav_fn nav_function_named(const char *name)
{
    for (int i = 0; i < NAV_N_FUNCTIONS; ++i) if (strcmp(NAV_FUNCTIONS[i].name, name) == 0) return NAV_FUNCTIONS[i].fn;
    return NULL;
}

int nav_call(nav_work *work, nav_fn f, const double *a, const double *b, const double *c,
             double *r0, double *r1, double *r2, double *r3)
{
    const casadi_real *arg[NAV_MAX_ARG] = {a, b, c};
    casadi_real *res[NAV_MAX_RES] = {r0, r1, r2, r3};
    return f(arg, res, work->iw, work->w, 0);
}

int nav_image_at(nav_work *work, const nav_navfn *fn, const double *x, const double *geometry, const double *goal,
                 nav_image_eval *out)
{
    const casadi_real *arg[NAV_MAX_ARG] = {x, geometry, goal};
    casadi_real *res[NAV_MAX_RES] = {&out->phi, &out->omp, out->grad_z, out->L, out->curv};
    fn->image(arg, res, work->iw, work->w, 0);
    return !isnan(out->phi);
}
