/* The unicycle's hybrid law's modes (nav.h, nav_across): when mode down sets out across the level sets of phi,
 * which way, when across turns back or gives up, and where it lands on the goal's stable manifold.  The
 * simulator, the camera loop and the image servo run it after each accepted step (or held command). */
#include <string.h>
#include "nav.h"

void nav_across_init(nav_across *a, long max_steps, double max_turn)
{
    memset(a, 0, sizeof *a);
    a->mode = NAV_MODE_DOWN;
    a->level = NAV_ACROSS_LEVEL;
    a->max_steps = max_steps;
    a->max_turn = max_turn;
}

int nav_across_armed(const nav_across *a) { return a->tries < NAV_ACROSS_TRIES; }

/* Mode down turns at x (a try): down to the goal if x is on its stable manifold, else across, the way along the
 * level set that alternates from try to try (J B^T grad phi on odd tries).  Returns 1 (the law changed). */
static int set_out(nav_across *a, const nav_across_ops *ops, const double *x)
{
    double b = ops->landing(ops->ctx, x, 1), share, phi;
    a->tries++;
    a->mode = NAV_MODE_DOWN;
    a->crossed = 1;
    if (b == 0 || isnan(b)) return 1;
    ops->seen(ops->ctx, &share, &phi);
    a->crossed = 0;
    a->side = b > 0 ? 1 : -1;
    a->least = fabs(b);
    a->turned = 0;
    a->sign = a->tries % 2 ? 1 : -1;
    a->mode = NAV_MODE_ACROSS;
    a->entry_share = share;
    a->entry_phi = phi;
    a->bound = phi;
    a->steps = 0;
    a->turn = 0;
    a->theta = x[0];
    return 1;
}

/* Mode across, after an accepted step of *h to xn.  If landing's sign changed (or it is 0), the step is cut by
 * NAV_ACROSS_HALVINGS bisections of *h (ops->cut: each cut kept only if acceptable) to end where it changes; if
 * some cut lands at the goal, that is the stable manifold: the step ends on it and the mode turns down.
 * Otherwise the rest jumped between other rest points: across goes on, from the new side.  While on its side,
 * it turns back (NAV_ACROSS_TURN, once) or gives up for a lower level (nav.h).  Returns whether the law changed. */
static int crossing(nav_across *a, const nav_across_ops *ops, double *h, double *xn)
{
    double b = ops->landing(ops->ctx, xn, 0), share, phi;
    if (isnan(b)) return 0;             /* no landing (the pose not seen): no evidence of a crossing */
    if (b * a->side > 0) {
        ops->seen(ops->ctx, &share, &phi);
        a->least = fmin(a->least, fabs(b));
        a->turn += fabs(remainder(xn[0] - a->theta, 2 * M_PI));   /* going round, or back and forth */
        a->theta = xn[0];
        /* nearing a rest point of the down flow, or going round without reaching the manifold */
        int toward_rest = share < NAV_ACROSS_TURN * a->entry_share || ++a->steps > a->max_steps
                          || a->turn > a->max_turn;
        if (!toward_rest && !(fabs(b) > 2 * a->least)) return 0;
        if (a->turned) {                /* it turned back once already: down, to try again from half this level */
            if (!toward_rest) return 0;
            a->mode = NAV_MODE_DOWN;
            a->level = 0.5 * phi;
            return 1;
        }
        a->sign = -a->sign;
        a->turned = 1;
        a->entry_share = share;
        a->entry_phi = phi;
        a->steps = 0;
        a->turn = 0;
        return 1;
    }
    double lo = 0, hi = *h, xm[NAV_MAX_X], cut[NAV_MAX_X];
    int onto = b == 0;                  /* a landing at the goal: the manifold, not a border of other rests' basins */
    memcpy(cut, xn, sizeof cut);
    for (int i = 0; i < NAV_ACROSS_HALVINGS; ++i) {
        double mid = 0.5 * (lo + hi), bm = NAN;
        if (!ops->cut(ops->ctx, mid, xm) || (bm = ops->landing(ops->ctx, xm, 1)) * a->side > 0) {
            lo = mid;
        } else {
            hi = mid;
            onto |= bm == 0;
            memcpy(cut, xm, sizeof cut);
        }
    }
    if (!onto) {                        /* the down flow's rest jumped between other rest points: go on across */
        a->side = b > 0 ? 1 : -1;
        a->least = fabs(b);
        return 1;
    }
    memcpy(xn, cut, sizeof cut);
    *h = hi;
    a->mode = NAV_MODE_DOWN;
    a->crossed = 1;
    if (ops->refresh) ops->refresh(ops->ctx, xn);   /* seen at the cut kept, not the last one tried */
    return 1;
}

int nav_across_watch(nav_across *a, double phi)
{
    if (!(a->mode == NAV_MODE_ACROSS && phi - a->bound > NAV_ACROSS_RISE * (1 - a->bound))) return 0;
    a->mode = NAV_MODE_DOWN;            /* phi rose across (a wrong model's level sets are not the true ones): */
    a->tries = NAV_ACROSS_TRIES;        /* down, which does not raise it, from here on */
    return 1;
}

int nav_across_after(nav_across *a, const nav_across_ops *ops, double *h, double *xn)
{
    double share, phi;
    ops->seen(ops->ctx, &share, &phi);
    if (nav_across_watch(a, phi)) return 1;
    int changed = a->mode == NAV_MODE_ACROSS && crossing(a, ops, h, xn);
    ops->seen(ops->ctx, &share, &phi);
    if (nav_across_armed(a) && a->mode == NAV_MODE_DOWN
        && (share < NAV_ACROSS_SHARE || (!a->crossed && phi <= a->level)))
        changed = set_out(a, ops, xn);
    return changed;
}
