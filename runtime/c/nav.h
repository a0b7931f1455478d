/* navservo's hand-written C runtime: the pieces every compiled loop shares.
 *
 * The generated functions (generated/navservo_generated.h, CasADi's calling convention) and
 * their batch kernels (generated/navservo_batch.h) are reached through the tables of
 * generated/navservo_module.c; the enumerations shared with Python come from
 * generated/navservo_enums.h (rendered from navservo/registry.py).
 * Nothing here depends on Python: ext.c is the only file that includes Python.h.
 *
 *   call.c       calling a generated function (and the image-space function of a navigation function)
 *   mat3.c       small vectors and 3x3 matrices: norms, products, determinant, solves, eigenvalues
 *   pose.c       the pose inverse c^-1 (the pose whose image is a measured z)
 *   metric.c     the image metric G = L^T L + m S, its inertia, kinetic energy and damping; the barrier
 *   rules.c      the gain rule and the inertia rule (declared in servo.h for the C user)
 *   verdict.c    the pose error and the end of a run
 *   hold.c       the zero-order hold over one period and the safeguard that shortens a held command
 *   integrate.c  one explicit (DOPRI5) and one stiff (ROS2) step behind a right-hand side
 *   record.c     the sample recorder, thinned evenly when full
 *   plants.c     the plants (continuous flow and exact zero-order-hold motion)
 *   simulate.c   the closed-loop simulator of a navigation function
 *   laws.c, estimators.c, camera_loop.c   the camera in the loop of every law (comparison)
 *   se3.c        a body in space: exp and log of SO(3), a held twist's motion, n x n solves, the pose filter
 *   se3_loop.c   the SE(3) camera loop of every law on the sphere target (compare-se3)
 */
#ifndef NAV_H
#define NAV_H

#include <math.h>
#include <stddef.h>
#include "navservo_generated.h"
#include "navservo_batch.h"
#include "navservo_enums.h"

#ifdef __cplusplus
extern "C" {
#endif

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* ---- dimensions --------------------------------------------------------------------
 *
 * A problem's pose q lists its rotation, then its translation: (theta, x, y) for a body in the plane
 * (nq = 3 values, nt = 2 of them lengths); a body in space lists 3 and 3.  A state is x = (q, qdot),
 * 2 nq values (a first-order plant keeps qdot zero); a command u has nu values (nq for a fully
 * actuated plant, 2 for a unicycle's (v, omega)).  The generic machinery reads them: the integrator,
 * the recorder, the plants, the zero-order hold and its safeguard, the run verdicts.  The planar
 * navigation function, the 1-D camera's laws and estimators are the planar problem's own. */
#define NAV_MAX_Q 6                       /* the largest pose */
#define NAV_MAX_X (2 * NAV_MAX_Q)         /* the largest state (q, qdot) */
#define NAV_MAX_U NAV_MAX_Q               /* the largest command */
typedef struct {
    int nq, nt, nu;                       /* the pose's values, how many of them are lengths, the command's */
    unsigned lengths;                     /* bit i: component i of x = (q, qdot) is a length or its rate */
} nav_dims;
/* The dimensions (nq, nt, nu), with their lengths' bits. */
#define NAV_LENGTH_BITS(nq, nt) ((((1u << (nt)) - 1) << ((nq) - (nt))) | (((1u << (nt)) - 1) << (2 * (nq) - (nt))))
#define NAV_DIMS(nq, nt, nu) {(nq), (nt), (nu), NAV_LENGTH_BITS(nq, nt)}
/* The planar body, fully actuated: (3, 2, 3). */
extern const nav_dims NAV_PLANAR;
/* The planar body on a unicycle: its pose, the command (v, omega): (3, 2, 2). */
extern const nav_dims NAV_UNICYCLE;
/* Whether component i of a pose, a velocity or a state x = (q, qdot) is a length (or a length's rate). */
static inline int nav_is_length(const nav_dims *d, int i) { return (d->lengths >> i) & 1u; }

/* A generated function, in CasADi's calling convention. */
typedef int (*nav_fn)(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w, int mem);
/* Its batch kernel (generated/navservo_batch.h): n rows of arg[0] and of every res[j]. */
typedef int (*nav_batch_fn)(casadi_int n, const casadi_real **arg, casadi_real **res);

/* One generated function: its inputs (the first batched) and outputs, by size. */
typedef struct {
    const char *name, *doc;
    nav_fn fn;
    nav_batch_fn batch;           /* fn over n rows of input 0 and of every output, vectorised, bit-identical */
    int n_in, n_out;
    const char *in_name[NAV_MAX_ARG], *out_name[NAV_MAX_RES];
    long in_size[NAV_MAX_ARG], out_size[NAV_MAX_RES];
} nav_function;

/* A navigation function phi (with 1 - phi and grad phi), its Hessian variant, and its image-space
 * function (phi, 1 - phi, grad_z phi, L = dz/dq, qdot^T D^2 z qdot at x = (q, qdot)). */
typedef struct {
    const char *name, *blowup, *image_name;
    double k;                     /* the k it is specialised for; 0: any k (read from the goal input) */
    nav_fn eval, evalh, image;
    long n_geometry, n_goal;
} nav_navfn;

extern const nav_function NAV_FUNCTIONS[];
extern const int NAV_N_FUNCTIONS;
extern const nav_navfn NAV_NAVFNS[];
extern const int NAV_N_NAVFNS;
extern const char NAV_SIGNATURES[];

/* Work arrays large enough for any generated function. */
typedef struct {
    casadi_int iw[NAV_MAX_IW + 1];
    casadi_real w[NAV_MAX_W + 1];
} nav_work;

/* A standard normal deviate from the stream *state (splitmix64 and Box-Muller): the same stream for the same seed. */
static inline double nav_normal(unsigned long long *state)
{
    double u[2];
    for (int i = 0; i < 2; ++i) {
        unsigned long long z = (*state += 0x9E3779B97F4A7C15ULL);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
        u[i] = (double)((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
    }
    return sqrt(-2 * log1p(-u[0])) * cos(2 * M_PI * u[1]);
}

/* ---- call.c ------------------------------------------------------------------------- */

/* The generated function of this name, or NULL. */
nav_fn nav_function_named(const char *name);
/* f(a, b[, c]) -> (r0, r1, r2, r3): a generated function of up to three inputs and four outputs. */
int nav_call(nav_work *work, nav_fn f, const double *a, const double *b, const double *c,
             double *r0, double *r1, double *r2, double *r3);

/* What a navigation function's image-space function gives at x = (q, qdot). */
typedef struct {
    double phi, omp;
    double grad_z[3];             /* gradient of phi in the image z */
    double L[9];                  /* L = dz/dq, row-major: the interaction matrix */
    double curv[3];               /* qdot^T (d^2 z_i / dq^2) qdot: z'' = J q'' + curv */
} nav_image_eval;

/* The image-space quantities at x = (q, qdot); 0 outside V. */
int nav_image_at(nav_work *work, const nav_navfn *fn, const double *x, const double *geometry, const double *goal,
                 nav_image_eval *out);

/* ---- mat3.c ------------------------------------------------------------------------- */

/* Matrices are 3x3, row-major; each sum runs over its terms in index order. */
/* sqrt(sum v_i^2) of n values. */
static inline double nav_norm(const double *v, int n)
{
    double s = 0;
    for (int i = 0; i < n; ++i) s += v[i] * v[i];
    return sqrt(s);
}
/* The norm of n values of a pose difference, a velocity or a state (nav_dims d) with lengths in units of
 * the body's length scale: so that one tolerance means the same for a body of any size. */
static inline double nav_scaled_norm(const nav_dims *d, const double *v, int n, double scale)
{
    double s = 0;
    for (int i = 0; i < n; ++i) {
        double a = nav_is_length(d, i) ? v[i] / scale : v[i];
        s += a * a;
    }
    return sqrt(s);
}
/* At = A^T. */
static inline void nav_mat3_transpose(const double *A, double *At)
{
    for (int i = 0; i < 3; ++i) for (int j = 0; j < 3; ++j) At[3 * j + i] = A[3 * i + j];
}
/* C = A B (C must not be A or B). */
static inline void nav_mat3_mul(const double *A, const double *B, double *C)
{
    for (int i = 0; i < 3; ++i) for (int j = 0; j < 3; ++j)
        C[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
}
/* C += A B, one product at a time (C = 0 first gives A B summed from zero). */
static inline void nav_mat3_muladd(const double *A, const double *B, double *C)
{
    for (int i = 0; i < 3; ++i) for (int j = 0; j < 3; ++j)
        for (int k = 0; k < 3; ++k) C[3 * i + j] += A[3 * i + k] * B[3 * k + j];
}
/* G = A^T A. */
static inline void nav_mat3_gram(const double *A, double *G)
{
    for (int i = 0; i < 3; ++i) for (int j = 0; j < 3; ++j)
        G[3 * i + j] = A[i] * A[j] + A[3 + i] * A[3 + j] + A[6 + i] * A[6 + j];
}
/* y = A x (y must not be x). */
static inline void nav_mat3_vec(const double *A, const double *x, double *y)
{
    for (int i = 0; i < 3; ++i) y[i] = A[3 * i] * x[0] + A[3 * i + 1] * x[1] + A[3 * i + 2] * x[2];
}
/* y += A x, the three products added to y in order. */
static inline void nav_mat3_vecadd(const double *A, const double *x, double *y)
{
    for (int i = 0; i < 3; ++i) y[i] = y[i] + A[3 * i] * x[0] + A[3 * i + 1] * x[1] + A[3 * i + 2] * x[2];
}
static inline double nav_det3(const double *A)
{
    return A[0] * (A[4] * A[8] - A[5] * A[7]) - A[1] * (A[3] * A[8] - A[5] * A[6]) + A[2] * (A[3] * A[7] - A[4] * A[6]);
}
/* x = A^-1 b for a 3x3 A (Cramer's rule). */
void nav_solve3(const double *A, const double *b, double *x);
/* x = A^-1 b for a symmetric positive definite 3x3 A (Cholesky). */
void nav_solve_spd3(const double *A, const double *b, double *x);
/* The squares of A's singular values, ascending, into sq: one-sided Jacobi (Hestenes), which rotates A's
 * columns (A becomes A V, V orthogonal) until they are orthogonal to rounding (at most NAV_JACOBI_SWEEPS
 * sweeps), then their squared norms.  Each to a few ulps of itself when scaling A's columns can make A well
 * conditioned (Demmel and Veselic 1992), where forming A^T A would lose cond(A)^2 eps of the smallest. */
#define NAV_JACOBI_SWEEPS 32
void nav_mat3_singular_squares(double *A, double *sq);

/* ---- pose.c ------------------------------------------------------------------------- */

/* c^-1(z) into q, backward stable: a pose in V whose image is z to rounding.  The closed form
 * (navservo_pose_from_image) misses z by about eps / v near edge-on and can round to the mirror
 * pose (v < 0); such a pose is reflected back (navservo_mirror_pose), then Newton's method on
 * c(q) = z with the exact interaction matrix runs while the miss exceeds NAV_POSE_ROUNDING eps |z|
 * and falls (at most NAV_POSE_NEWTON steps, each halved up to NAV_POSE_HALVINGS times).  Returns 1, or 0 with q NaN for z outside I. */
#define NAV_POSE_NEWTON 16
#define NAV_POSE_HALVINGS 30
#define NAV_POSE_ROUNDING 4
int nav_pose_from_image(nav_work *work, const double *geometry, const double *z, double *q);

/* ---- metric.c ----------------------------------------------------------------------- */

/* The barrier potential -log(1 - phi), from phi where it is small and from 1 - phi near 1: accurate both ways. */
double nav_log_barrier(double phi, double one_minus_phi);
/* The image metric G = L^T L + m S (L = dz/dq, m > 0 the inertia at the state, nav_image_inertia;
 * S = diag(1, 1/l^2, 1/l^2) with l the body's scale, so that m weighs turning and moving a body length
 * alike at any size): its kinetic energy qdot^T G qdot / 2 = |J qdot|^2 / 2 + m |qdot|_l^2 / 2. */
double nav_image_kinetic(const double *J, double inertia, double scale, const double *qdot);
/* The second-order image law's damping: K_d (1 + NAV_KINETIC_DAMPING T / gain), T its kinetic energy.  Any
 * damping >= 0 only removes energy, so the certificate stands; more of it where the body is fast keeps a
 * wrong camera model's error (its curvature and interaction matrix, both met at speed) from carrying the
 * body across the barrier (the README's results measure it). */
#define NAV_KINETIC_DAMPING 4.0
double nav_image_damping(double damping, double kinetic, double gain);
/* The goal's image-space stiffness: Hess_z phi at the goal is diag(w) (verify, claim 6), and root_w[i] = sqrt(w_i) =
 * |beta'(z*_i)| sqrt(2 / D^(1/k)), D = prod_{i<j} (y*_i - y*_j)^2, from the blown-up goal image y*, the blow-up's
 * slope beta' at z* and k (the gain rule's weights). */
void nav_goal_root_weights(const double *ystar, const double *slope, double k, double *root_w);
/* The second-order image law's damping weights rho_i = sqrt(w_i / min_j w_j) >= 1 of the goal's image stiffness
 * Hess_z phi = diag(w) (nav_goal_root_weights, from y*, the blow-up's slope at z* and k).  The law damps each
 * feature's image velocity z'_i by K_d' rho_i (nav_image_brake): each image direction at the goal as its stiffness
 * needs, as the slowest is damped by K_d. */
void nav_damping_weights(const double *ystar, const double *slope, double k, double *rho);
/* Navigation function fn's blow-up at the goal image z* (the prepared geometry): the blown-up image y* (the goal
 * input's first three values) and its slope beta'(z*): 1, or 0 (both NaN) if the blow-up is not compiled. */
int nav_goal_blowup(nav_work *work, const nav_navfn *fn, const double *geometry, const double *zstar, double *ystar,
                    double *slope);
/* The k of navigation function fn with goal input goal: the one it is specialised for, or the input's. */
static inline double nav_goal_k(const nav_navfn *fn, const double *goal) { return fn->k > 0 ? fn->k : goal[3]; }
/* The second-order image law's braking acceleration: -G^-1 K_d' (G + (1 - phi)^2 J^T diag(rho - 1) J) qdot =
 * -K_d' qdot - G^-1 J^T (K_d' (1 - phi)^2 (rho - 1) * J qdot), for the damping K_d' (nav_image_damping), the
 * weights rho and 1 - phi at the state.  Its power against the energy is at most -K_d' qdot^T G qdot (claim 8): at
 * least the scalar damping's, more along the image directions that are stiff at the goal, and faded toward dV,
 * where the goal's stiffness says nothing (and a wrong model's extra braking there slowed the MuJoCo polygon
 * fourfold).  With K_d G alone a mode of local rate r has damping ratio K_d / (2 sqrt(r)), and a wrong model's
 * coupling of a stiff, lightly damped image direction into the others can make the goal unstable (a limit cycle
 * about it, in view). */
void nav_image_brake(const double *J, double inertia, double scale, double damping, const double *rho,
                     double one_minus_phi, const double *qdot, double *brake);
/* G = J^T J + m S (row-major 3x3): the image metric itself. */
void nav_image_metric(const double *J, double inertia, double scale, double *G);
/* The admissible velocity nearest G^-1 g in G's norm, for a plant whose velocities are q' = B u (B 3x2,
 * row-major): u = (B^T G B)^-1 B^T g.  Then g . B u = |B^T g|^2_(B^T G B)^-1 >= 0, so u = -(this of grad
 * phi) never raises phi.  Returns 0 (u NaN) where the 2x2 solve is numerically singular: its determinant
 * below NAV_ADMISSIBLE_CANCEL of the product of its diagonal (more than 8 digits cancel: B's columns
 * nearly parallel, e.g. a camera mounted ~1e4 body lengths from the axle) or not finite. */
#define NAV_ADMISSIBLE_CANCEL 1e-8
int nav_admissible_direction(const double *B, const double *G, const double *g, double *u);
/* The admissible directions at unit speed, |B u| = 1 in the pose's scaled norm sqrt(dtheta^2 + (dx^2 + dy^2) /
 * scale^2): w[0..1] along the level set of phi, J B^T g (J the quarter turn, so g . B w = 0), w[2..3] along
 * d (the down direction of nav_admissible_direction), and w[4] = |B d|; 0 where B^T g is.  w[5]: the share
 * of the gradient the base can follow, |B^T g| / |g| in the metrics (B^T G B)^-1 and G^-1: 1 where it is
 * admissible, 0 where the down flow rests. */
void nav_level_direction(const double *B, const double *G, const double *g, const double *d, double scale,
                         double *w);
/* The metric of the unicycle's law: the image metric (image != 0) with its inertia near the goal, toward dV
 * (nav_image_inertia) and the body's scale, or the identity. */
typedef struct {
    int image;
    double inertia, far_inertia, scale;
} nav_unicycle_metric;
struct nav_plant_params_s;
/* The hybrid unicycle law (unicycle_law "hybrid"; across.c, run by simulate.c, camera_loop.c and servo.c).  Its first mode down turns across
 * once phi <= NAV_ACROSS_LEVEL (away from dV, where the level sets hug its corners), or where the share of the
 * gradient the base can follow (nav_level_direction) is below NAV_ACROSS_SHARE (near where the down flow rests).
 * Across, it adds NAV_ACROSS_DESCENT of the down direction to the level set's (so phi falls, if slowly, as the
 * step control needs); its way along the level set alternates from try to try (J B^T grad phi first); it
 * turns back (once) where the share has fallen below NAV_ACROSS_TURN of the share it set out with (it nears a
 * rest point of the down flow), where the landing's offset has grown to twice its least (it moves away from the
 * manifold), or after NAV_ACROSS_STEPS accepted steps without reaching it; after that it tries again from half
 * the level.  Down from the manifold, it sets out again where the share falls below NAV_ACROSS_SHARE (the
 * crossing ended near the manifold, not on it, and the flow nears a rest short of the goal); NAV_ACROSS_TRIES
 * set-outs in all.  Which side of the goal's stable manifold a pose is on is judged by
 * the down flow run at rtol NAV_ACROSS_SIDE_RTOL (or the run's, if tighter) until its share is below
 * NAV_ACROSS_SIDE_REST; the step that crosses it is cut to end on it by NAV_ACROSS_HALVINGS bisections at the
 * run's own tolerance. */
#define NAV_ACROSS_LEVEL 0.7
#define NAV_ACROSS_SHARE 0.05
#define NAV_ACROSS_DESCENT 1e-3
#define NAV_ACROSS_TURN 0.25
#define NAV_ACROSS_STEPS 4000
#define NAV_ACROSS_TRIES 4
#define NAV_ACROSS_SIDE_RTOL 1e-6
#define NAV_ACROSS_SIDE_REST 1e-4
#define NAV_ACROSS_HALVINGS 40
/* Across ends for good (mode down, no try left) where the phi the law sees has risen above where it set out by
 * more than this fraction of the margin 1 - phi left there: never on the exact model (across never raises it past
 * that level), the evidence of a wrong one, whose level sets are not the true ones. */
#define NAV_ACROSS_RISE 0.25
/* The image servo's hybrid (servo.c): its landings end within NAV_ACROSS_LANDING_TOL (body lengths) of the goal,
 * after at most NAV_ACROSS_LANDING_STEPS frames (held: the servo's rollout) or integrator steps (continuous, the
 * camera loop's: the simulator's down flow at rtol NAV_ACROSS_LANDING_RTOL, atol NAV_ACROSS_LANDING_ATOL, first
 * step NAV_ACROSS_LANDING_H0, Options' defaults); held across gives up after NAV_ACROSS_TIME seconds. */
#define NAV_ACROSS_LANDING_TOL 1e-6
#define NAV_ACROSS_LANDING_STEPS 100000
#define NAV_ACROSS_LANDING_RTOL 1e-8
#define NAV_ACROSS_LANDING_ATOL 1e-11
#define NAV_ACROSS_LANDING_H0 1e-3
#define NAV_ACROSS_TIME 60.0
/* Held across, the base turns back (or gives up) once it has turned this far in all without crossing: it goes
 * round a focus of the level set's motion, or its held commands chatter back and forth about a point. */
#define NAV_ACROSS_HELD_TURN (2 * M_PI)
/* A landing of held commands (the servo's rollout) ends, precise, where the share is below this (not precise:
 * below NAV_ACROSS_SIDE_REST): such a flow nears a rest short of the goal only exponentially, never quite
 * still. */
#define NAV_ACROSS_HELD_REST 1e-7
/* The hybrid's state (across.c): its mode (NAV_MODE_DOWN, NAV_MODE_ACROSS) and how it got there. */
typedef struct {
    int mode;
    double sign;                          /* across: which way along the level set, +1 or -1 */
    double side, least;                   /* across: the side of the stable manifold it set out from; least |landing| */
    double entry_share, entry_phi;        /* across: the share and phi where it set out (or turned back) */
    double bound;                         /* across: phi where it set out (turning back keeps it) */
    long steps, max_steps;                /* across: accepted steps (or held commands) since then; the most it takes */
    double turn, max_turn, theta;         /* across: how far q's angle turned since then, back and forth (the
                                           * base's turning), the most it takes (INFINITY: no limit), and that
                                           * angle at the last step */
    int turned;                           /* across: it has turned back (once at most) */
    int crossed;                          /* it has crossed onto the stable manifold: down to the goal */
    int tries;                            /* its tries across so far */
    double level;                         /* its first mode down turns across below this phi */
} nav_across;
/* What the hybrid asks of the loop that runs it (ctx its state): landing, the base's lateral offset where its
 * down motion from q comes to rest (0 if it converges; precise: within a thousandth of the tolerance, the
 * bisection's; NaN: no landing); seen, the share and phi at the last state the law saw; cut, the accepted step
 * cut to length h (its end in x): 1 if the cut step is acceptable (in V, and its certificate holds: phi not
 * risen, or not above the level across may reach); refresh (or NULL), the law seen at x, the cut kept. */
typedef struct {
    double (*landing)(void *ctx, const double *q, int precise);
    void (*seen)(void *ctx, double *share, double *phi);
    int (*cut)(void *ctx, double h, double *x);
    void (*refresh)(void *ctx, const double *x);
    void *ctx;
} nav_across_ops;
/* Mode down, at the first level, no try yet; across turns back, or gives up, after max_steps accepted steps or
 * once the base has turned max_turn radians (going round a focus of the level set's motion). */
void nav_across_init(nav_across *a, long max_steps, double max_turn);
/* Across ends for good where phi, as the law sees it (the image's, through the model), has risen above where it
 * set out (NAV_ACROSS_RISE): returns 1 if it did.  nav_across_after watches the phi it sees; a loop that
 * decides on predictions (the servo) watches what its frames show. */
int nav_across_watch(nav_across *a, double phi);
/* Whether the hybrid may still set out across (it has tries left). */
int nav_across_armed(const nav_across *a);
/* After an accepted step of length *h that ended at xn (the law saw xn last): the mode's switches.  A crossing
 * of the stable manifold cuts the step (*h and xn become the cut's).  Returns 1 if the law changed. */
int nav_across_after(nav_across *a, const nav_across_ops *ops, double *h, double *xn);
/* The landing of the simulator's down flow (ops->landing) from q, the run's options o (the kinematic unicycle's)
 * and limits: the base's lateral offset where it rests, 0 if it converges; *evals grows by its evaluations. */
double nav_unicycle_landing(const nav_navfn *fn, const double *q, const double *geometry, const double *goal,
                            const double *goal_q, const nav_sim_options *o, const nav_run_limits *run, int precise,
                            long *evals);
/* The unicycle's projected law at the pose q (mode down): phi, 1 - phi and d = (B^T G B)^-1 B^T grad phi
 * (nav_admissible_direction; u = -gain s d never raises phi), and if w != NULL (6 values) the unit-speed
 * directions of nav_level_direction (mode across).  Returns 1; 0 outside V (phi NaN); -1 where the 2x2 solve is
 * numerically singular (d NaN).  The simulator's and the image servo's law. */
int nav_unicycle_descent(nav_work *work, const nav_navfn *fn, const double *q, const double *geometry,
                         const double *goal, const nav_unicycle_metric *m, const struct nav_plant_params_s *pp,
                         double *phi, double *omp, double *d, double *w);
/* out = G^-1 (J^T r + plus) for an image-space vector r (plus: a pose-space term, or NULL). */
void nav_image_direction(const double *J, double inertia, double scale, const double *r, const double *plus,
                         double *out);
/* The image law's inertia grows toward dV: m(q) = m + phi(q)^2 m_far, with m_far = tr(S^-1/2 J*^T J* S^-1/2) /
 * NAV_IMAGE_CAP from J* = dz/dq at the goal (nav_far_inertia).  At the goal it is m, and flat there (the local
 * rates and the gain rule are unchanged); where phi ~ 1, over most of V, the metric weighs the pose in every
 * direction at least 1 / NAV_IMAGE_CAP as much as the image does at the goal, so it cannot turn a small error
 * of the model's interaction matrix into a large one: with the true L = L^ (I + Delta), phi still decreases
 * wherever |S^1/2 Delta S^-1/2| < 1 / sqrt(cond(S^-1/2 G S^-1/2)) (`navservo verify`, claim 10), and a wrong
 * feature spacing b is exactly
 * Delta = diag(0, b - 1, b - 1).  Any smooth positive definite metric keeps the navigation function's
 * guarantees on the exact model; second order, the law adds -G^-1 (mdot / 2) S qdot (nav_image_drift), which
 * keeps its energy identity (claim 8) with m(q) in the kinetic energy. */
#define NAV_IMAGE_CAP 30.0
double nav_far_inertia(const double *Jstar, double scale);
/* nav_far_inertia at the goal q* of navigation function fn (its J from fn->image at rest); 0 if q* is outside V. */
double nav_far_inertia_at(nav_work *work, const nav_navfn *fn, const double *goal_q, const double *geometry,
                          const double *goal, double scale);
double nav_image_inertia(double inertia, double far_inertia, double phi);
/* plus = (mdot / 2) S qdot, mdot = 2 m_far phi phi', phi' = grad_z phi . J qdot: the second-order law's term
 * for the inertia's change (b = -G^-1 (J^T curv + plus)). */
void nav_image_drift(const double *J, double far_inertia, double phi, double scale, const double *grad_z,
                     const double *qdot, double *plus);

/* ---- integrate.c -------------------------------------------------------------------- */

/* A right-hand side dx = f(x) of at most NAV_MAX_X states: 0, or the END reason that stops it
 * (NAV_END_LEFT_VIEW outside V, NAV_END_SINGULAR where a law's matrix is singular). */
typedef int (*nav_rhs_fn)(void *ctx, const double *x, double *dx);
/* k = W^-1 r with W = I - gh A, A the Jacobian (or its stiff part) the context holds. */
typedef void (*nav_solve_fn)(void *ctx, double gh, const double *r, double *k);

/* One Dormand-Prince 5(4) step of size h from x (n values of a state of dimensions d) with k[0] = f(x).
 * On success (0): xn (NAV_MAX_X values, zero past n), k[6] = f(xn) (first same as last), the error
 * scaled as nav_error_norm's in *err, and h |lambda| estimated from the last two stages in *stiffness
 * (may be NULL).  Else the failing stage's code. */
int nav_dopri5_step(nav_rhs_fn f, void *ctx, const nav_dims *d, int n, const double *x, double k[7][NAV_MAX_X],
                    double h, double atol, double rtol, double scale, double *xn, double *err, double *stiffness);
/* One step of the L-stable Rosenbrock method ROS2 (Verwer et al. 1999) from x with f0 = f(x):
 * xn (NAV_MAX_X values, zero past n), fn = f_end(xn) (f_end may also update the context's Jacobian) and est, the embedded
 * order-1 error vector.  Returns 0, or the failing stage's code. */
int nav_ros2_step(nav_rhs_fn f, nav_rhs_fn f_end, nav_solve_fn solve, void *ctx, int n, const double *x,
                  const double *f0, double h, double *xn, double *fn, double *est);
/* max_i |e_i| / (atol_i + rtol max(|x_i|, |xn_i|)): the scaled norm of an error estimate of n values of a
 * state of dimensions d, atol_i = atol for angles and atol * scale for lengths and their rates (the body's
 * scale): the same at any size. */
double nav_error_norm(const nav_dims *d, int n, const double *x, const double *xn, const double *e, double atol,
                      double rtol, double scale);
/* The step-size factor after an accepted step of scaled error err, for a method of that order. */
double nav_grow(double err, double order);
/* The step-size factor after a step rejected for its error. */
double nav_shrink(double err, double order);

/* ---- record.c ----------------------------------------------------------------------- */

/* Samples of a run: t and up to 5 more channels of `width` values a sample, at most cap kept;
 * when full, every other sample is dropped and the keeping rate halves. */
typedef struct {
    double *t, *channel[5];
    int width[5], channels;
    long cap, count, stride, seen;
} nav_record;

/* The slot for a sample at t, with t written (or -1: not kept).  `force` keeps it whatever
 * the rate (the first and last samples), unless the last kept sample is at the same t. */
long nav_record_slot(nav_record *r, double t, int force);

/* ---- verdict.c ---------------------------------------------------------------------- */

/* The pose error |q - q*| of x = (q, qdot), lengths in units of scale: the rotation's components wrapped to
 * (-pi, pi] (theta's in the plane: the pose, not its chart; a body in space needs its own rotation
 * distance, which this componentwise one is not). */
double nav_pose_error(const nav_dims *d, const double *x, const double *goal_q, double scale);

/* When a run ends: at the goal (pose error and, second order, speed within tol, both with lengths in
 * units of scale), diverged (|x_i| >= diverged_at), out of time or out of steps. */
typedef struct {
    const nav_dims *dims;
    const double *goal_q;
    double tol, t_max, max_steps, diverged_at;
    int second_order;
    double scale;
} nav_limits;

/* The END reason a run has reached at (t, x) after `steps` steps, or -1 to go on. */
int nav_verdict(const nav_limits *lim, double t, const double *x, long steps);

/* ---- plants.c ----------------------------------------------------------------------- */

/* What a plant reads beside the state and the command: the unicycle's camera, its mount (theta, x, y) and
 * the prepared geometry its generated field depends on (H0).  A fully actuated plant reads nothing (NULL). */
typedef struct nav_plant_params_s {
    nav_view_kind camera;
    double mount[3];
    const double *geometry;
    double inertia;                       /* the second-order base's rotational inertia over its mass (length^2) */
} nav_plant_params;

/* A plant of any dimensions d: the state x = (q, qdot) (2 d->nq values), the command u (d->nu). */
typedef struct {
    /* dx/dt of state x = (q, qdot) under command u (velocity, torque, or a unicycle's (v, omega)) */
    void (*flow)(const nav_dims *d, const nav_plant_params *p, const double *x, const double *u, double *dx);
    /* the exact motion over tau seconds with u held */
    void (*hold)(const nav_dims *d, const nav_plant_params *p, const double *x, const double *u, double tau,
                 double *xs);
} nav_plant;

/* The unicycle's admissible field B(q), row-major 3x2: q' = B(q) (v, omega) (the generated
 * navservo_unicycle_onboard or _fixed). */
void nav_unicycle_field(const nav_plant_params *p, const double *q, double *B);
/* The base's pose relative to its pose at the goal pose goal_q of the body (the generated posture): (heading
 * psi, lateral b, forward a), and its Jacobian d/dq into J (9, row-major) unless J is NULL. */
void nav_unicycle_posture(const nav_plant_params *p, const double *q, const double *goal_q, double *posture,
                          double *J);

extern const nav_plant NAV_PLANTS[NAV_N_PLANT];

/* ---- hold.c ------------------------------------------------------------------------- */

/* Whether state x is inside V, for a loop's own notion of it. */
typedef int (*nav_inside_fn)(void *ctx, const double *x);
/* The length of the straight step of the body's origin (the pose's translation) from pose a to b. */
double nav_step_length(const nav_dims *d, const double *a, const double *b);
/* |qdot| of a state x = (q, qdot) of dimensions d. */
double nav_speed(const nav_dims *d, const double *x);

/* One period T of a zero-order hold: xs = the state after T, checked inside V at `substeps`
 * evenly spaced points (stopping at the first outside); adds the body origin's path length (the
 * translation's, straight between the points) to *path (if not NULL).  Returns 1 if every check was inside. */
int nav_hold_period(const nav_plant *plant, const nav_plant_params *params, const nav_dims *d, nav_inside_fn inside,
                    void *ctx, const double *x, const double *u, double T, int substeps, double *xs, double *path);

/* |u| (n values) scaled down to umax if umax > 0 (same direction). */
void nav_limit(double *u, int n, double umax);

/* The certificate of a law at state x (phi's order, or its second-order energy): 0 outside V. */
typedef int (*nav_certificate_fn)(void *ctx, const double *x, double *value);

/* The most visibility checks of a held command per period: enough to resolve any path a period
 * covers, few enough that a check stays a fraction of a millisecond (and an int). */
#define NAV_MAX_SUBSTEPS 1024

/* An option vector's substeps as the check loops read it: options are validated where they are made
 * (Options, nav_servo_init); this keeps a bad vector from disabling the checks (below 1) or from
 * overflowing the cast. */
static inline int nav_substeps(double substeps)
{
    return substeps >= NAV_MAX_SUBSTEPS ? NAV_MAX_SUBSTEPS : substeps >= 1 ? (int)substeps : 1;
}

/* What a held command is checked against: the plant, the certificate, the period and its
 * visibility checks, the command limit (0: none) and the plant's order. */
typedef struct {
    const nav_plant *plant;
    const nav_plant_params *params;       /* the plant's (NULL: fully actuated) */
    const nav_dims *dims;                 /* second order: fully actuated (nu = nq) */
    nav_certificate_fn certificate;
    nav_inside_fn inside;                 /* whether a state is in V, where the certificate's value is not needed:
                                           * the same test as the certificate's, cheaper (NULL: the certificate) */
    void *ctx;
    double hold;
    int substeps;
    double umax;
    int second_order;
    nav_inside_fn robust;                 /* a stricter test of every checked state (NULL: none) */
    double reach;                         /* how many periods the held command is checked over (the substeps
                                           * spread over them, the certificate at the last): 1, or 0 (the same) */
} nav_hold_check;

#define NAV_HOLD_HALVINGS 40              /* how far a held command is shortened before it stops */
/* The reach of the fully actuated first-order plant's check where the law is told of no image noise: a command
 * that keeps the model's body in V, and its certificate not risen, half a period beyond the period, does not
 * overshoot within it when the true image moves up to half again as fast as the model says (a focal length or a
 * feature spacing off by tens of percent: docs/calibration.md).  Under noise the checks of the pose filter's
 * sigma points govern instead (there this reach moved the comparison's noise cells both ways, with no gain). */
#define NAV_HOLD_REACH 1.5

/* The discrete-time safeguard of a certified law: shorten the command u held from x0 (toward
 * zero, first order; toward the torque that stops the body within the period, second order),
 * halving the step until holding it one period stays in V at every substep, does not increase
 * the certificate and (second order) leaves the body able to stop inside V; if no halving does,
 * the stopping command itself (first order: zero, which keeps the state). */
int nav_shorten_hold(const nav_hold_check *h, const double *x0, double *u);

/* ---- simulate.c --------------------------------------------------------------------- */

/* One trajectory of navigation function fn from x0 = (q0, qdot0) under options o and limits run (results
 * by NAV_SIM_RES_*); samples into r (cap < 2: none).  Returns the sample count. */
long nav_simulate(const nav_navfn *fn, const double *x0, const double *geometry, const double *goal,
                  const double *goal_q, const nav_sim_options *o, const nav_run_limits *run, nav_record *r,
                  double *res);

/* ---- camera_loop.c ------------------------------------------------------------------ */

/* The inputs of a camera loop: the true geometry, the law's model of it, the goal as the law knows it. */
typedef struct {
    const nav_dims *dims;                 /* the body's and the plant's (NAV_PLANAR: the 1-D camera's servo) */
    const nav_navfn *fn;
    const double *truth, *model, *goal, *zstar, *qstar, *goal_q;
    const nav_servo_options *servo;       /* the law's servo */
    const nav_run_limits *run;
    const nav_loop_options *loop;
} nav_loop_problem;

/* One camera-loop trajectory from x0 = (q0, qdot0, noise seed) (results by NAV_CMP_RES_*); samples
 * of (t, x) into r.  Returns the sample count, or nav_servo_setup's error (< 0, nav_servo_message) before any
 * work if it refuses the servo's options.  On the unicycle the true base runs loop->speed_gain times the command with
 * its camera at the loop's true mount (the servo's options hold the model's); path_length is the base's, and
 * reversals counts its changes of direction. */
long nav_camera_loop(const nav_loop_problem *p, const double *x0, nav_record *r, double *res);

/* ---- se3.c -------------------------------------------------------------------------- */

/* A pose in space is the 12 values the SE(3) generated functions take: R row-major, then p (the target frame in
 * the camera frame); a twist u = (v, w) moves it by p' = v, R' = [w]x R. */
#define NAV_SE3_POSE 12
/* The SE(3) functions' target input (f, alpha, rho, point, tangent) and navservo_se3_law's goal (mu*, gain). */
#define NAV_SE3_TARGET 9
#define NAV_SE3_GOAL 8
/* K = [w]x, row-major. */
static inline void nav_skew(const double *w, double *K)
{
    K[0] = 0, K[1] = -w[2], K[2] = w[1];
    K[3] = w[2], K[4] = 0, K[5] = -w[0];
    K[6] = -w[1], K[7] = w[0], K[8] = 0;
}
/* R = exp([w]x) (Rodrigues' formula; its series below 1e-8 rad). */
void nav_rotation(const double *w, double *R);
/* w = theta u of the rotation R (theta in [0, pi]): the angle atan2 of the skew and symmetric parts, accurate near
 * 0 and pi alike; the inverse of nav_rotation. */
void nav_rotation_vector(const double *R, double *w);
/* R made the nearest rotation (its polar factor) by Newton's iteration R <- (R + R^-T) / 2, for an R within a
 * step's error of one, det R > 0 (at most NAV_ORTHONORMAL_ITERATIONS). */
#define NAV_ORTHONORMAL_ITERATIONS 8
void nav_orthonormalize(double *R);
/* The pose H moved by the twist u held tau seconds: exactly (R <- exp(tau [w]x) R, p <- p + tau v). */
void nav_se3_held(const double *H, const double *u, double tau, double *out);
/* Pose and twist after t under a held twist rate tau from pose H with twist (v, w) (p' = v, R' = [w]x R,
 * (v, w)' = tau): p and the twist exact, R by Magnus' expansion to third order in t (its error O(t^5)). */
void nav_se3_held_rate(const double *H, const double *twist, const double *tau, double t, double *out, double *twist_out);
/* The pose error: the larger of the angle of R R*^T (radians) and |p - p*| / radius. */
double nav_se3_error(const double *H, const double *goal, double radius);
/* B <- A^-1 B for A n x n and B n x m, row-major (A overwritten): Gaussian elimination with partial pivoting.
 * Returns 1, or 0 where a pivot is zero or the solution not finite (A singular). */
int nav_solve_n(int n, double *A, double *B, int m);

/* An extended Kalman filter of the pose from frames of the sphere target (Python: navservo.se3.PoseFilter).  The
 * error state is (dp, dtheta), p = p^ + dp and R = exp([dtheta]x) R^, of covariance P.  A frame's pose (the
 * generated navservo_se3_pose_from_image) has covariance D Sigma D^T, D its twist per unit of zeta and Sigma the
 * image noise (f sigma on s and m, sigma on beta and on the tangent's angle); a twist (v, w) held dt seconds
 * moves the position to within motion_error |v| dt and the rotation to within motion_error |w| dt, and P grows by
 * 1 / memory each prediction (a fading memory of about that many frames). */
typedef struct {
    double H[NAV_SE3_POSE], P[36];
    int has;                              /* an estimate yet (the first readable frame sets it) */
    double noise, motion_error, memory;
} nav_se3_filter;
/* The estimate moved along the twist u held dt seconds (nothing before the first estimate).  Where a variance
 * exceeds NAV_SE3_FORGET (m^2 or rad^2: frames missed for long) or is not finite, the estimate is forgotten and
 * the next readable frame starts it again. */
#define NAV_SE3_FORGET 1e4
void nav_se3_filter_predict(nav_se3_filter *f, const double *u, double dt);
/* The pose H a frame zeta shows and its covariance cov (6 x 6) for image noise sigma `noise`, through the model's
 * target vector: 1, or 0 where zeta shows no pose in V. */
int nav_se3_filter_read(nav_work *work, const double *target, double noise, const double *zeta, double *H,
                        double *cov);
/* The estimate corrected by frame zeta (Joseph's form): 1, or 0 (left as predicted) where the frame shows no pose. */
int nav_se3_filter_update(nav_se3_filter *f, nav_work *work, const double *target, const double *zeta);

/* ---- se3_loop.c --------------------------------------------------------------------- */

/* One SE(3) camera-loop problem: the true target and the law's model of it (the generated functions' target
 * vectors (f, alpha, rho, point, tangent)), the goal as each knows it, the options and the limits (tol, t_max,
 * max_steps, rtol, atol, h0; scale the true sphere's radius). */
typedef struct {
    const nav_se3_loop_options *o;
    const nav_run_limits *run;
    const double *truth, *model;
    const double *goal_q;                 /* the true goal pose, where the error is measured */
    const double *model_goal;             /* the law's goal pose: the model's reading of the taught image */
    const double *goal_input;             /* navservo_se3_law's goal input: the model's mu* and the gain */
    const double *taught;                 /* the image the true camera showed at the goal, as the model reads it */
} nav_se3_problem;
/* The image zeta the true camera shows read as the law's model computes it from the same pixels: its outline's
 * radii f tan(theta -+ beta) read as the angles atan(r / f_model) (a wrong focal length); the marked point and the
 * tangent are pixels already. */
void nav_se3_as_model_reads(const nav_se3_problem *p, double *zeta);
/* The pose H the law's model reads from zeta: 1, or 0 where it reads none. */
int nav_se3_read(nav_work *work, const nav_se3_problem *p, const double *zeta, double *H);
/* The law's twist u at the model's pose H and the image zeta (IBVS's features): 1, or 0 where the law is not
 * defined (outside V, or IBVS's L singular). */
int nav_se3_command(nav_work *work, const nav_se3_problem *p, const double *H, const double *zeta, double *u);
/* The navigation-function laws' hold certificate: u halved (up to NAV_SE3_HALVINGS times, then zero) until the
 * model's pose H moved by u held `period` stays in the model's V at each of the options' substeps and phi at its
 * end is not above phi at H. */
#define NAV_SE3_HALVINGS 30
void nav_se3_certify(nav_work *work, const nav_se3_problem *p, const double *H, double period, double *u);
/* The second-order law's rate at the model's state (H, twist) (navservo_se3_second_order; goal2: mu*, the gain and
 * the damping), and its hold certificate: tau blended toward the stop -twist / period (up to NAV_SE3_HALVINGS
 * halvings of the law's share, then the stop) until holding it a period keeps the model's body in V at each of the
 * options' substeps, ends with the energy not above its value at (H, twist), and can brake in V from there (at
 * constant deceleration within half a period's travel).  1 if the law's rate (or a blend) held; else the stop is
 * written, uncertified (braking can raise the energy), and 0 returned, or -1 where the law is not defined at
 * (H, twist) (outside V, or not finite). */
int nav_se3_rate(nav_work *work, const nav_se3_problem *p, const double *goal2, const double *H, const double *twist,
                 double period, double *tau);
/* One run from x0 = (pose (12), noise seed) (results by NAV_CMP_RES_*: reason, t, error, path_length, steps).
 * Continuous (hold 0): Dormand-Prince 5(4) on (R, p) under the law's twist at the exact image, R made orthonormal
 * after each step, a step ending outside V shortened; a run that cannot stay in V has left the view.  Sampled: a
 * frame each period (delay frames late, noisy), the twist held a period exactly with V checked at substeps
 * points; the pose read from a late frame is brought to the present along the twists held since, and a
 * navigation-function law's twist is certified on the model first (nav_se3_certify). */
void nav_se3_camera_loop(const nav_se3_problem *p, const double *x0, double *res);
/* NULL if the options are usable (the loop trusts them), else "member: why". */
const char *nav_se3_check(const nav_se3_loop_options *o);

#ifdef __cplusplus
}
#endif

#endif
