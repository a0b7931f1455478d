/* The polygon servo (servo.h): a palette of edge servos and the supervisor that picks which acts. */
#include <string.h>
#include "servo.h"

static int wrap(int i, int n) { return ((i % n) + n) % n; }

int nav_polygon_graph(int n, int goal_edge, int *parent, int *level, int *order)
{
    if (n < 1) return NAV_POLYGON_E_EDGES;
    if (!(goal_edge >= 0 && goal_edge < n)) return NAV_POLYGON_E_GOAL_EDGE;
    int reached = 0;
    for (int i = 0; i < n; ++i) parent[i] = -2;            /* -2: not reached yet */
    parent[goal_edge] = -1, level[goal_edge] = 0;
    if (order) order[reached] = goal_edge;
    ++reached;
    for (int step = 1; step <= n / 2; ++step) {
        for (int direction = -1; direction <= 1; direction += 2) {
            int j = wrap(goal_edge + direction * step, n);
            if (parent[j] != -2) continue;                 /* reached from the other side */
            parent[j] = wrap(j - direction, n), level[j] = step;
            if (order) order[reached] = j;
            ++reached;
        }
    }
    return 0;
}

int nav_polygon_thresholds(int n, const int *parent, double margin, const double *prepared, double *threshold,
                           int *bad)
{
    if (!(margin > 0 && margin < 1)) return NAV_POLYGON_E_MARGIN;
    double least = INFINITY;
    for (int i = 0; i < n; ++i) threshold[i] = 0;
    for (int j = 0; j < n; ++j) {
        if (parent[j] < 0) continue;
        if (!(prepared[j] > 0)) {
            if (bad) *bad = j;
            return NAV_POLYGON_E_SUBGOAL;
        }
        double m = margin * prepared[j];
        int p = parent[j];
        threshold[p] = threshold[p] == 0 ? m : fmin(m, threshold[p]);
    }
    for (int i = 0; i < n; ++i) if (threshold[i] > 0) least = fmin(least, threshold[i]);
    for (int i = 0; i < n; ++i) if (threshold[i] == 0) threshold[i] = least;     /* a leaf */
    return 0;
}

int nav_polygon_choose(int n, const int *level, const double *threshold, const double *margin, int active)
{
    int best = -1;
    for (int i = 0; i < n; ++i)
        if (margin[i] >= threshold[i] && (best < 0 || level[i] < level[best])) best = i;
    if (active >= 0) return best >= 0 && level[best] < level[active] ? best : active;
    if (best >= 0) return best;
    double deepest = -INFINITY;               /* outside every domain (a start): the deepest usable edge */
    for (int i = 0; i < n; ++i) {
        if (!isfinite(margin[i])) continue;
        double depth = log(margin[i]) - log(threshold[i]);
        if (best < 0 || depth > deepest) best = i, deepest = depth;
    }
    return best;
}

static int second_order(const nav_servo *e) { return e->opt.plant == NAV_PLANT_SECOND_ORDER; }

double nav_polygon_margin(nav_servo *e, const double *q, const double *qdot)
{
    if (qdot == NULL || !second_order(e)) {
        double phi, omp, grad[3];
        nav_call(&e->work, e->fn->eval, q, e->model, e->goal, &phi, &omp, grad, NULL);
        return isnan(phi) ? NAN : omp;
    }
    double x[6] = {q[0], q[1], q[2], qdot[0], qdot[1], qdot[2]}, kinetic;
    nav_image_eval img;
    if (!nav_image_at(&e->work, e->fn, x, e->model, e->goal, &img)) return NAN;
    if (e->opt.metric == NAV_METRIC_IMAGE)
        kinetic = nav_image_kinetic(img.L, nav_image_inertia(e->opt.inertia, e->far_inertia, img.phi),
                                    e->opt.metric_scale, qdot);
    else kinetic = 0.5 * (qdot[0] * qdot[0] + qdot[1] * qdot[1] + qdot[2] * qdot[2]);
    double m = img.omp * exp(-kinetic / e->opt.gain);
    return m > 0 ? m : NAN;
}

/* Whether the polygon's vertices are finite, distinct (relative to their size), counter-clockwise,
 * strictly convex and wind once (as navservo.Polygon checks them). */
static int convex_polygon(int n, const double (*V)[2])
{
    double size = 0, winding = 0;
    for (int i = 0; i < n; ++i) {
        if (!(isfinite(V[i][0]) && isfinite(V[i][1]))) return 0;
        size = fmax(size, fmax(fabs(V[i][0]), fabs(V[i][1])));
    }
    for (int i = 0; i < n; ++i) {
        const double *a = V[i], *b = V[(i + 1) % n], *c = V[(i + 2) % n];
        double l1 = hypot(b[0] - a[0], b[1] - a[1]), l2 = hypot(c[0] - b[0], c[1] - b[1]);
        if (!(l1 > 1e-12 * size && l2 > 1e-12 * size)) return 0;
        double u[2] = {(b[0] - a[0]) / l1, (b[1] - a[1]) / l1}, w[2] = {(c[0] - b[0]) / l2, (c[1] - b[1]) / l2};
        double turn = u[0] * w[1] - u[1] * w[0];
        if (!(turn > 0)) return 0;
        winding += atan2(turn, u[0] * w[0] + u[1] * w[1]);
    }
    return fabs(winding - 2 * M_PI) <= 1e-9;
}

void nav_polygon_edge(const double *vertices, int n, int i, const double *f, double *features, double *frame)
{
    const double *a = vertices + 2 * i, *b = vertices + 2 * ((i + 1) % n);
    double side[2] = {b[0] - a[0], b[1] - a[1]}, length = hypot(side[0], side[1]);
    frame[0] = atan2(side[1] / length, side[0] / length);          /* as navservo.Polygon: the unit side's angle */
    frame[1] = a[0], frame[2] = a[1];
    for (int k = 0; k < 3; ++k) features[k] = f[k] * length;
}

int nav_polygon_servo_init(nav_polygon_servo *s, const nav_polygon_params *p)
{
    int n = p->n, err;
    double prepared[NAV_POLYGON_MAX_EDGES];
    s->bad_edge = -1;
    if (!(n >= 3 && n <= NAV_POLYGON_MAX_EDGES)) return NAV_POLYGON_E_EDGES;
    if (!convex_polygon(n, p->vertices)) return NAV_POLYGON_E_VERTICES;
    for (int i = 0; i < n; ++i) {
        const double *f = p->feature_fractions[i];
        if (!(0 < f[0] && f[0] < f[1] && f[1] < f[2] && f[2] < 1)) {
            s->bad_edge = i;
            return NAV_POLYGON_E_FRACTIONS;
        }
    }
    if ((err = nav_polygon_graph(n, p->goal_edge, s->parent, s->level, NULL)) != 0) return err;
    if (!(p->margin > 0 && p->margin < 1)) return NAV_POLYGON_E_MARGIN;
    for (int i = 0; i < n; ++i) {
        nav_servo_params e = p->law;
        if (e.plant == NAV_PLANT_UNICYCLE && e.law == NAV_LAW_NF) e.law = NAV_LAW_NF_DOWN;   /* the hybrid's
                                           * switching is one edge's: each edge runs its projected gradient */
        nav_polygon_edge(&p->vertices[0][0], n, i, p->feature_fractions[i], e.features, e.edge_frame);
        for (int k = 0; k < 3; ++k) e.goal[k] = i == p->goal_edge ? p->goal[k] : p->subgoal[i][k];
        e.gain = p->gain[i], e.inertia = p->inertia[i];
        if ((err = nav_servo_init(&s->edge[i], &e)) != 0) {
            s->bad_edge = i;
            return err;
        }
    }
    for (int j = 0; j < n; ++j)                      /* each subgoal's margin in the domain it prepares */
        prepared[j] = s->parent[j] < 0 ? 0 : nav_polygon_margin(&s->edge[s->parent[j]], s->edge[j].qstar, NULL);
    if ((err = nav_polygon_thresholds(n, s->parent, p->margin, prepared, s->threshold, &s->bad_edge)) != 0) return err;
    s->n = n, s->goal_edge = p->goal_edge;
    nav_polygon_servo_reset(s);
    return 0;
}

int nav_polygon_servo_setup(nav_polygon_servo *s, int n, const nav_servo *edges, int goal_edge, const int *level,
                            const double *threshold)
{
    s->bad_edge = -1;
    if (!(n >= 1 && n <= NAV_POLYGON_MAX_EDGES)) return NAV_POLYGON_E_EDGES;
    if (!(goal_edge >= 0 && goal_edge < n)) return NAV_POLYGON_E_GOAL_EDGE;
    s->n = n, s->goal_edge = goal_edge;
    memcpy(s->edge, edges, n * sizeof *edges);
    memcpy(s->level, level, n * sizeof *level);
    memcpy(s->threshold, threshold, n * sizeof *threshold);
    for (int i = 0; i < n; ++i) s->parent[i] = -1;   /* not needed to step */
    s->mode = goal_edge;
    return 0;
}

/* The edge to act after every edge's servo stepped with these statuses (nav_polygon_servo_step). */
static int supervise(nav_polygon_servo *s, const int *status, const double *qdot)
{
    double margin[NAV_POLYGON_MAX_EDGES];
    int source = -1, usable = 0;
    for (int i = 0; i < s->n; ++i)
        if (status[i] == NAV_SERVO_OK && (source < 0 || i == s->mode)) source = i;
    if (source < 0) return s->mode;                   /* no usable frame: the acting edge goes on */
    const double *q = nav_servo_pose(&s->edge[source]);
    for (int i = 0; i < s->n; ++i) {
        margin[i] = status[i] == NAV_SERVO_OK ? nav_polygon_margin(&s->edge[i], q, qdot) : NAN;
        usable += isfinite(margin[i]);
    }
    if (!usable) return source;
    return nav_polygon_choose(s->n, s->level, s->threshold, margin, source == s->mode ? s->mode : -1);
}

int nav_polygon_servo_step(nav_polygon_servo *s, const double *const z[], double t, const double *qdot, double *u)
{
    nav_servo before[NAV_POLYGON_MAX_EDGES];          /* a refused frame changes nothing */
    double command[NAV_POLYGON_MAX_EDGES][3];
    int status[NAV_POLYGON_MAX_EDGES], n = s->n;
    memcpy(before, s->edge, n * sizeof *before);
    for (int i = 0; i < n; ++i) {
        status[i] = nav_servo_step(&s->edge[i], z[i], t, qdot, command[i]);
        if (status[i] < 0) {
            memcpy(s->edge, before, n * sizeof *before);
            return status[i];
        }
    }
    int mode = n > 1 ? supervise(s, status, qdot) : s->mode;
    if (n > 1) for (int i = 0; i < n; ++i) nav_servo_hold(&s->edge[i], command[mode]);
    for (int i = 0; i < n; ++i) if (i != mode) nav_servo_idle(&s->edge[i], before[i].boosts);
    s->mode = mode;
    memcpy(u, command[mode], sizeof command[mode]);
    return status[mode];
}

int nav_polygon_servo_mode(const nav_polygon_servo *s) { return s->mode; }

void nav_polygon_servo_reset(nav_polygon_servo *s)
{
    for (int i = 0; i < s->n; ++i) nav_servo_reset(&s->edge[i]);
    s->mode = s->goal_edge;
}

const double *nav_polygon_servo_pose(const nav_polygon_servo *s) { return nav_servo_pose(&s->edge[s->mode]); }

const char *nav_polygon_message(int code)
{
    switch (code) {
    case NAV_POLYGON_E_EDGES: return "n: a polygon servo needs 3 to NAV_POLYGON_MAX_EDGES edges";
    case NAV_POLYGON_E_VERTICES: return "vertices: need finite, distinct, counter-clockwise vertices of a strictly "
                                        "convex polygon";
    case NAV_POLYGON_E_FRACTIONS: return "feature_fractions: need 0 < f1 < f2 < f3 < 1 on every edge";
    case NAV_POLYGON_E_GOAL_EDGE: return "goal_edge: must be an edge index, 0 <= goal_edge < n";
    case NAV_POLYGON_E_MARGIN: return "margin: must lie in (0, 1)";
    case NAV_POLYGON_E_SUBGOAL: return "subgoal: an edge's subgoal is not in view of the edge it prepares";
    default: return nav_servo_message(code);
    }
}
