/* The tables through which navservo's hand-written C (runtime/c/) reaches the CasADi-generated
 * functions of navservo_generated.h: every function with its inputs and outputs, and every navigation
 * function with its Hessian variant.
 *
 * Rendered by navservo.derive from derive/templates/module.c.j2; do not edit.
 * Regenerate with `navservo generate`.
 */
#include "nav.h"

const nav_function NAV_FUNCTIONS[] = {
    {"navservo_prepare", "navservo_prepare(geometry, prepared): the prepared geometry every other function takes: geometry-only terms computed once",
     navservo_prepare, 1, 1,
     {"geometry"}, {"prepared"},
     {11}, {13}},
    {"navservo_sense", "navservo_sense(q, geometry, z, v, depth, visible): image z = c(psi(q)), facing v, feature depths and visibility (1 or 0), unmasked",
     navservo_sense, 2, 4,
     {"q", "geometry"}, {"z", "v", "depth", "visible"},
     {3, 13}, {3, 1, 3, 1}},
    {"navservo_interaction", "navservo_interaction(q, geometry, z, L): image z and the interaction matrix L = dz/dq (row-major 3x3) of classical IBVS; NaN outside V",
     navservo_interaction, 2, 2,
     {"q", "geometry"}, {"z", "L"},
     {3, 13}, {3, 9}},
    {"navservo_pose_from_image", "navservo_pose_from_image(z, geometry, q): closed-form c^-1: the configuration q whose edge has image z; NaN outside I",
     navservo_pose_from_image, 2, 1,
     {"z", "geometry"}, {"q"},
     {3, 13}, {3}},
    {"navservo_blowup_rational", "navservo_blowup_rational(z, geometry, y): blow-up y = b(z), beta = z / ((zE - z)(zE + z)), footnote 6 of the paper; NaN outside (-zE, zE)",
     navservo_blowup_rational, 2, 1,
     {"z", "geometry"}, {"y"},
     {3, 13}, {3}},
    {"navservo_eval_rational", "navservo_eval_rational(q, geometry, goal, phi, one_minus_phi, grad): phi, 1 - phi and grad phi (stable forms), beta = z / ((zE - z)(zE + z)), footnote 6 of the paper; NaN outside V",
     navservo_eval_rational, 3, 3,
     {"q", "geometry", "goal"}, {"phi", "one_minus_phi", "grad"},
     {3, 13, 4}, {1, 1, 3}},
    {"navservo_eval4_rational", "navservo_eval4_rational(q, geometry, goal, phi, one_minus_phi, grad): as navservo_eval_rational, specialised for k = 4 (no log, exp or pow; the goal's k unused)",
     navservo_eval4_rational, 3, 3,
     {"q", "geometry", "goal"}, {"phi", "one_minus_phi", "grad"},
     {3, 13, 4}, {1, 1, 3}},
    {"navservo_evalh_rational", "navservo_evalh_rational(q, geometry, goal, phi, one_minus_phi, grad, hess): phi, 1 - phi, grad phi and its Hessian (row-major), beta = z / ((zE - z)(zE + z)), footnote 6 of the paper; NaN outside V",
     navservo_evalh_rational, 3, 4,
     {"q", "geometry", "goal"}, {"phi", "one_minus_phi", "grad", "hess"},
     {3, 13, 4}, {1, 1, 3, 9}},
    {"navservo_blowup_tan", "navservo_blowup_tan(z, geometry, y): blow-up y = b(z), beta = tan(pi z / (2 zE)); NaN outside (-zE, zE)",
     navservo_blowup_tan, 2, 1,
     {"z", "geometry"}, {"y"},
     {3, 13}, {3}},
    {"navservo_eval_tan", "navservo_eval_tan(q, geometry, goal, phi, one_minus_phi, grad): phi, 1 - phi and grad phi (stable forms), beta = tan(pi z / (2 zE)); NaN outside V",
     navservo_eval_tan, 3, 3,
     {"q", "geometry", "goal"}, {"phi", "one_minus_phi", "grad"},
     {3, 13, 4}, {1, 1, 3}},
    {"navservo_eval4_tan", "navservo_eval4_tan(q, geometry, goal, phi, one_minus_phi, grad): as navservo_eval_tan, specialised for k = 4 (no log, exp or pow; the goal's k unused)",
     navservo_eval4_tan, 3, 3,
     {"q", "geometry", "goal"}, {"phi", "one_minus_phi", "grad"},
     {3, 13, 4}, {1, 1, 3}},
    {"navservo_evalh_tan", "navservo_evalh_tan(q, geometry, goal, phi, one_minus_phi, grad, hess): phi, 1 - phi, grad phi and its Hessian (row-major), beta = tan(pi z / (2 zE)); NaN outside V",
     navservo_evalh_tan, 3, 4,
     {"q", "geometry", "goal"}, {"phi", "one_minus_phi", "grad", "hess"},
     {3, 13, 4}, {1, 1, 3, 9}},
};
const int NAV_N_FUNCTIONS = 12;

const nav_navfn NAV_NAVFNS[] = {
    {"navservo_eval_rational", "rational", 0, navservo_eval_rational, navservo_evalh_rational, 13, 4},
    {"navservo_eval4_rational", "rational", 4, navservo_eval4_rational, navservo_evalh_rational, 13, 4},
    {"navservo_eval_tan", "tan", 0, navservo_eval_tan, navservo_evalh_tan, 13, 4},
    {"navservo_eval4_tan", "tan", 4, navservo_eval4_tan, navservo_evalh_tan, 13, 4},
};
const int NAV_N_NAVFNS = 4;

/* Names, sizes and fields of every function's inputs and outputs, as JSON. */
const char NAV_SIGNATURES[] = "{\"navservo_prepare\":{\"inputs\":[{\"name\":\"geometry\",\"size\":11,\"fields\":[\"f\",\"alpha\",\"pi1\",\"pi2\",\"pi3\",\"h0_theta\",\"h0_x\",\"h0_y\",\"te_theta\",\"te_x\",\"te_y\"]}],\"outputs\":[{\"name\":\"prepared\",\"size\":13}]},\"navservo_sense\":{\"inputs\":[{\"name\":\"q\",\"size\":3,\"fields\":[\"theta\",\"x\",\"y\"]},{\"name\":\"geometry\",\"size\":13,\"fields\":[\"f\",\"pi1\",\"pi2\",\"pi3\",\"h0_x\",\"h0_y\",\"te_x\",\"te_y\",\"tan_alpha\",\"cos_h0\",\"sin_h0\",\"cos_te\",\"sin_te\"]}],\"outputs\":[{\"name\":\"z\",\"size\":3},{\"name\":\"v\",\"size\":1},{\"name\":\"depth\",\"size\":3},{\"name\":\"visible\",\"size\":1}]},\"navservo_interaction\":{\"inputs\":[{\"name\":\"q\",\"size\":3,\"fields\":[\"theta\",\"x\",\"y\"]},{\"name\":\"geometry\",\"size\":13,\"fields\":[\"f\",\"pi1\",\"pi2\",\"pi3\",\"h0_x\",\"h0_y\",\"te_x\",\"te_y\",\"tan_alpha\",\"cos_h0\",\"sin_h0\",\"cos_te\",\"sin_te\"]}],\"outputs\":[{\"name\":\"z\",\"size\":3},{\"name\":\"L\",\"size\":9}]},\"navservo_pose_from_image\":{\"inputs\":[{\"name\":\"z\",\"size\":3,\"fields\":[\"z1\",\"z2\",\"z3\"]},{\"name\":\"geometry\",\"size\":13,\"fields\":[\"f\",\"pi1\",\"pi2\",\"pi3\",\"h0_x\",\"h0_y\",\"te_x\",\"te_y\",\"tan_alpha\",\"cos_h0\",\"sin_h0\",\"cos_te\",\"sin_te\"]}],\"outputs\":[{\"name\":\"q\",\"size\":3}]},\"navservo_blowup_rational\":{\"inputs\":[{\"name\":\"z\",\"size\":3,\"fields\":[\"z1\",\"z2\",\"z3\"]},{\"name\":\"geometry\",\"size\":13,\"fields\":[\"f\",\"pi1\",\"pi2\",\"pi3\",\"h0_x\",\"h0_y\",\"te_x\",\"te_y\",\"tan_alpha\",\"cos_h0\",\"sin_h0\",\"cos_te\",\"sin_te\"]}],\"outputs\":[{\"name\":\"y\",\"size\":3}]},\"navservo_eval_rational\":{\"inputs\":[{\"name\":\"q\",\"size\":3,\"fields\":[\"theta\",\"x\",\"y\"]},{\"name\":\"geometry\",\"size\":13,\"fields\":[\"f\",\"pi1\",\"pi2\",\"pi3\",\"h0_x\",\"h0_y\",\"te_x\",\"te_y\",\"tan_alpha\",\"cos_h0\",\"sin_h0\",\"cos_te\",\"sin_te\"]},{\"name\":\"goal\",\"size\":4,\"fields\":[\"ystar1\",\"ystar2\",\"ystar3\",\"k\"]}],\"outputs\":[{\"name\":\"phi\",\"size\":1},{\"name\":\"one_minus_phi\",\"size\":1},{\"name\":\"grad\",\"size\":3}]},\"navservo_eval4_rational\":{\"inputs\":[{\"name\":\"q\",\"size\":3,\"fields\":[\"theta\",\"x\",\"y\"]},{\"name\":\"geometry\",\"size\":13,\"fields\":[\"f\",\"pi1\",\"pi2\",\"pi3\",\"h0_x\",\"h0_y\",\"te_x\",\"te_y\",\"tan_alpha\",\"cos_h0\",\"sin_h0\",\"cos_te\",\"sin_te\"]},{\"name\":\"goal\",\"size\":4,\"fields\":[\"ystar1\",\"ystar2\",\"ystar3\",\"k\"]}],\"outputs\":[{\"name\":\"phi\",\"size\":1},{\"name\":\"one_minus_phi\",\"size\":1},{\"name\":\"grad\",\"size\":3}]},\"navservo_evalh_rational\":{\"inputs\":[{\"name\":\"q\",\"size\":3,\"fields\":[\"theta\",\"x\",\"y\"]},{\"name\":\"geometry\",\"size\":13,\"fields\":[\"f\",\"pi1\",\"pi2\",\"pi3\",\"h0_x\",\"h0_y\",\"te_x\",\"te_y\",\"tan_alpha\",\"cos_h0\",\"sin_h0\",\"cos_te\",\"sin_te\"]},{\"name\":\"goal\",\"size\":4,\"fields\":[\"ystar1\",\"ystar2\",\"ystar3\",\"k\"]}],\"outputs\":[{\"name\":\"phi\",\"size\":1},{\"name\":\"one_minus_phi\",\"size\":1},{\"name\":\"grad\",\"size\":3},{\"name\":\"hess\",\"size\":9}]},\"navservo_blowup_tan\":{\"inputs\":[{\"name\":\"z\",\"size\":3,\"fields\":[\"z1\",\"z2\",\"z3\"]},{\"name\":\"geometry\",\"size\":13,\"fields\":[\"f\",\"pi1\",\"pi2\",\"pi3\",\"h0_x\",\"h0_y\",\"te_x\",\"te_y\",\"tan_alpha\",\"cos_h0\",\"sin_h0\",\"cos_te\",\"sin_te\"]}],\"outputs\":[{\"name\":\"y\",\"size\":3}]},\"navservo_eval_tan\":{\"inputs\":[{\"name\":\"q\",\"size\":3,\"fields\":[\"theta\",\"x\",\"y\"]},{\"name\":\"geometry\",\"size\":13,\"fields\":[\"f\",\"pi1\",\"pi2\",\"pi3\",\"h0_x\",\"h0_y\",\"te_x\",\"te_y\",\"tan_alpha\",\"cos_h0\",\"sin_h0\",\"cos_te\",\"sin_te\"]},{\"name\":\"goal\",\"size\":4,\"fields\":[\"ystar1\",\"ystar2\",\"ystar3\",\"k\"]}],\"outputs\":[{\"name\":\"phi\",\"size\":1},{\"name\":\"one_minus_phi\",\"size\":1},{\"name\":\"grad\",\"size\":3}]},\"navservo_eval4_tan\":{\"inputs\":[{\"name\":\"q\",\"size\":3,\"fields\":[\"theta\",\"x\",\"y\"]},{\"name\":\"geometry\",\"size\":13,\"fields\":[\"f\",\"pi1\",\"pi2\",\"pi3\",\"h0_x\",\"h0_y\",\"te_x\",\"te_y\",\"tan_alpha\",\"cos_h0\",\"sin_h0\",\"cos_te\",\"sin_te\"]},{\"name\":\"goal\",\"size\":4,\"fields\":[\"ystar1\",\"ystar2\",\"ystar3\",\"k\"]}],\"outputs\":[{\"name\":\"phi\",\"size\":1},{\"name\":\"one_minus_phi\",\"size\":1},{\"name\":\"grad\",\"size\":3}]},\"navservo_evalh_tan\":{\"inputs\":[{\"name\":\"q\",\"size\":3,\"fields\":[\"theta\",\"x\",\"y\"]},{\"name\":\"geometry\",\"size\":13,\"fields\":[\"f\",\"pi1\",\"pi2\",\"pi3\",\"h0_x\",\"h0_y\",\"te_x\",\"te_y\",\"tan_alpha\",\"cos_h0\",\"sin_h0\",\"cos_te\",\"sin_te\"]},{\"name\":\"goal\",\"size\":4,\"fields\":[\"ystar1\",\"ystar2\",\"ystar3\",\"k\"]}],\"outputs\":[{\"name\":\"phi\",\"size\":1},{\"name\":\"one_minus_phi\",\"size\":1},{\"name\":\"grad\",\"size\":3},{\"name\":\"hess\",\"size\":9}]}}";
