/* se3_example: navservo's SE(3) image servo closing a loop around a simulated pinhole camera watching the sphere
 * target, in plain C (the servo needs libm and nothing else; see runtime/c/servo.h, nav_se3_servo_*).
 *
 * Built by the project's CMake into build/ (which git ignores), from the repository root:
 *
 *   cmake -S . -B build && cmake --build build
 *
 * or against an installed libnavservo (cmake --install build --prefix P; PKG_CONFIG_PATH=P/lib/pkgconfig):
 *
 *   cc -O2 examples/se3_example.c $(pkg-config --cflags navservo) $(pkg-config --libs --static navservo)
 *
 *   build/se3_example                                  # 30 Hz, navservo's law, from the default start
 *   build/se3_example --start 0.2 -0.1 1.4 0 0 3.0     # the goal turned about the optical axis, from elsewhere
 *   build/se3_example --delay 2 --noise 0.003 --seed 4 --law pbvs
 *   build/se3_example --plant second-order             # the twist's rate commanded: forces and torques
 *
 * The problem is navservo's default SE(3) problem (navservo.config.SE3_DEFAULT): PinholeCamera(600, 0.5),
 * SphereTarget(0.1, point (0, 0.6, -0.8), tangent (1, 0, 0)), the goal at (0.05, 0.02, 1.0) turned by the axis
 * times angle (0, 0.2, 0); the servo's goal is the image the camera shows there.  --start x y z rx ry rz: the
 * sphere's centre in the camera frame and its rotation (an axis times its angle; default (0.15, -0.1, 1.3),
 * (0.3, -0.2, 0.5)).  The simulated camera sees the true pose with the same model (navservo_se3_image); the body
 * moves by the twist held between frames, exactly (nav_se3_held).  A frame reaches the servo --delay frames
 * after it is taken.  With --noise sigma the camera adds Gaussian noise (f sigma on s and m, sigma on beta and on
 * the tangent's angle; seeded by --seed) and the servo runs its pose filter with that sigma.  --law: nf (navservo's,
 * gain 0.5), nf-paper, ibvs-current, ibvs-desired, ibvs-mean or pbvs (gain 1).  Speed limits 1 m/s and 1 rad/s.
 * --plant second-order: the servo commands the twist's rate (law nf, damping 2 sqrt(2 gain), no speed limits), and
 * the body moves by the rate held between frames (nav_se3_held_rate), from rest.
 *
 * Prints the goal image ("goal_image" and its seven values), "frame t zeta1..zeta7 u1..u6 status" (second order
 * also "qdot1..qdot6", the twist the servo was given), a line a frame (the numbers in C's hexadecimal %a with
 * --exact, which read back bit for bit), then whether the body converged (pose error <= 1e-3, or 10 sigma under
 * noise: the rotation's angle in radians and the centre's distance in sphere radii; second order also the twist,
 * max(|w|, |v| / radius)).  Exit 0 converged, 1 not (or left the view), 2 bad input.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "servo.h"

static void usage(const char *name)
{
    fprintf(stderr, "usage: %s [--rate HZ] [--delay FRAMES] [--frames N] [--start X Y Z RX RY RZ] [--law LAW]"
                    " [--noise SIGMA] [--seed S] [--plant first-order|second-order] [--exact]\n", name);
    exit(2);
}

/* A twist's size against the tolerance: max(|w|, |v| / radius). */
static double speed(const double *qdot, double radius)
{
    return fmax(nav_norm(qdot + 3, 3), nav_norm(qdot, 3) / radius);
}

/* The number in argv[i], or a usage error naming the flag. */
static double number(int argc, char **argv, int i)
{
    char *end;
    if (i >= argc) usage(argv[0]);
    double v = strtod(argv[i], &end);
    if (end == argv[i] || *end != '\0') {
        fprintf(stderr, "%s: not a number: %s\n", argv[i - 1], argv[i]);
        exit(2);
    }
    return v;
}

/* The whole number in argv[i], from lo to hi, or a usage error naming the flag. */
static long whole(int argc, char **argv, int i, long lo, long hi)
{
    double v = number(argc, argv, i);
    if (!(v >= lo && v <= hi && v == floor(v))) {
        fprintf(stderr, "%s: must be a whole number from %ld to %ld, got %s\n", argv[i - 1], lo, hi, argv[i]);
        exit(2);
    }
    return (long)v;
}

/* A standard normal deviate: xorshift64* and Box-Muller (the example's camera noise). */
static double normal(unsigned long long *state)
{
    double u[2];
    for (int i = 0; i < 2; ++i) {
        *state ^= *state >> 12, *state ^= *state << 25, *state ^= *state >> 27;
        u[i] = ((*state * 2685821657736338717ULL) >> 11) * 0x1p-53 + 0x1p-54;   /* in (0, 1) */
    }
    return sqrt(-2 * log(u[0])) * cos(2 * M_PI * u[1]);
}

/* The pose (R row-major, p) of a centre and a rotation vector. */
static void pose_of(const double *position, const double *rotation, double *H)
{
    nav_rotation(rotation, H);
    memcpy(H + 9, position, 3 * sizeof *H);
}

/* What the camera shows at H (7 values) and whether the sphere is in view (V). */
static int camera(nav_work *work, const double *target, const double *H, double *zeta)
{
    double visible;
    nav_call(work, navservo_se3_image, H, target, NULL, zeta, &visible, NULL, NULL);
    return visible > 0.5;
}

int main(int argc, char **argv)
{
    static const char *laws[] = {NAV_SE3_LAW_NAMES};
    nav_se3_servo_params p = {
        .focal_length = 600.0, .half_angle = 0.5, .radius = 0.1, .point = {0.0, 0.6, -0.8}, .tangent = {1, 0, 0},
        .law = NAV_SE3_LAW_NF, .estimator = NAV_ESTIMATOR_FRAME, .gain = 0.5, .rate = 30.0, .delay = 0,
        .noise = 0.0, .vmax = 1.0, .wmax = 1.0, .substeps = 10,
        .plant = NAV_PLANT_FIRST_ORDER, .damping = 0.0,
    };
    double goal_position[3] = {0.05, 0.02, 1.0}, goal_rotation[3] = {0.0, 0.2, 0.0};
    double start[6] = {0.15, -0.1, 1.3, 0.3, -0.2, 0.5};
    long frames = 1200;
    int exact = 0;
    unsigned long long rng = 1;
    for (int i = 1; i < argc; ++i) {
        if (strcmp(argv[i], "--rate") == 0) p.rate = number(argc, argv, ++i);
        else if (strcmp(argv[i], "--delay") == 0) p.delay = (int)whole(argc, argv, ++i, 0, NAV_SERVO_MAX_DELAY);
        else if (strcmp(argv[i], "--frames") == 0) frames = whole(argc, argv, ++i, 0, 1000000000L);
        else if (strcmp(argv[i], "--noise") == 0) p.noise = number(argc, argv, ++i);
        else if (strcmp(argv[i], "--seed") == 0) rng = (unsigned long long)whole(argc, argv, ++i, 0, 1L << 52) + 1;
        else if (strcmp(argv[i], "--exact") == 0) exact = 1;
        else if (strcmp(argv[i], "--plant") == 0) {
            if (++i >= argc) usage(argv[0]);
            if (strcmp(argv[i], "second-order") == 0) p.plant = NAV_PLANT_SECOND_ORDER;
            else if (strcmp(argv[i], "first-order") != 0) {
                fprintf(stderr, "--plant: first-order or second-order; got %s\n", argv[i]);
                return 2;
            }
        }
        else if (strcmp(argv[i], "--start") == 0) for (int j = 0; j < 6; ++j) start[j] = number(argc, argv, ++i);
        else if (strcmp(argv[i], "--law") == 0) {
            if (++i >= argc) usage(argv[0]);
            int k = 0;
            while (k < NAV_N_SE3_LAW && strcmp(laws[k], argv[i]) != 0) ++k;
            if (k == NAV_N_SE3_LAW) {
                fprintf(stderr, "--law: one of nf, nf-paper, ibvs-current, ibvs-desired, ibvs-mean, pbvs; got %s\n",
                        argv[i]);
                return 2;
            }
            p.law = (nav_se3_law_kind)k;
            p.gain = k == NAV_SE3_LAW_NF ? 0.5 : 1.0;
        } else usage(argv[0]);
    }
    if (p.noise > 0) p.estimator = NAV_ESTIMATOR_EKF;
    int second = p.plant == NAV_PLANT_SECOND_ORDER;
    if (second) p.vmax = p.wmax = 0, p.damping = 2 * sqrt(2 * p.gain);   /* critically damped at the goal */

    nav_work work;
    double target[NAV_SE3_TARGET] = {p.focal_length, p.half_angle, p.radius, p.point[0], p.point[1], p.point[2],
                                     p.tangent[0], p.tangent[1], p.tangent[2]};
    double goal[NAV_SE3_POSE], H[NAV_SE3_POSE], next[NAV_SE3_POSE];
    pose_of(goal_position, goal_rotation, goal);
    camera(&work, target, goal, p.goal_image);        /* taught by showing: the image at the goal */
    pose_of(start, start + 3, H);
    static nav_se3_servo servo;                        /* no allocation: the servo is a plain struct */
    int err = nav_se3_servo_init(&servo, &p);
    if (err != 0) {
        fprintf(stderr, "se3_example: %s\n", nav_servo_message(err));
        return 2;
    }
    double taken[NAV_SERVO_MAX_DELAY + 1][7], T = 1.0 / p.rate, u[6], qdot[6] = {0}, qdot_next[6];
    if (!camera(&work, target, H, taken[0])) {
        fprintf(stderr, "--start: the sphere is not in view (wholly, its marked point facing the camera)\n");
        return 2;
    }
    printf("goal_image");
    for (int i = 0; i < 7; ++i) printf(exact ? " %a" : " %.6g", p.goal_image[i]);
    printf("\nframe t zeta1 zeta2 zeta3 zeta4 zeta5 zeta6 zeta7 u1 u2 u3 u4 u5 u6 status%s\n",
           second ? " qdot1 qdot2 qdot3 qdot4 qdot5 qdot6" : "");
    long k = 0;
    double error = nav_se3_error(H, goal, p.radius), tol = fmax(1e-3, 10 * p.noise);
    for (; k < frames && (error > tol || (second && speed(qdot, p.radius) > tol)); ++k) {
        for (int j = p.delay; j > 0; --j) memcpy(taken[j], taken[j - 1], sizeof taken[j]);
        camera(&work, target, H, taken[0]);
        if (p.noise > 0) {
            double *z = taken[0], f = p.focal_length;
            static const int at[4] = {0, 1, 3, 4};
            for (int i = 0; i < 4; ++i) z[at[i]] += f * p.noise * normal(&rng);
            z[2] += p.noise * normal(&rng);
            double angle = atan2(z[6], z[5]) + p.noise * normal(&rng);
            z[5] = cos(angle), z[6] = sin(angle);
        }
        const double *zeta = k >= p.delay ? taken[p.delay] : NULL;    /* nothing has arrived yet */
        int status = nav_se3_servo_step(&servo, zeta, (k - p.delay) * T, second ? qdot : NULL, u);
        if (status < 0) {
            fprintf(stderr, "se3_example: %s\n", nav_servo_message(status));
            return 2;
        }
        static const char *names[] = {NAV_SERVO_NAMES};
        const double *zp = zeta ? zeta : (const double[7]){NAN, NAN, NAN, NAN, NAN, NAN, NAN};
        printf("%ld", k);
        printf(exact ? " %a" : " %.6f", k * T);
        for (int i = 0; i < 7; ++i) printf(exact ? " %a" : " %.6g", zp[i]);
        for (int i = 0; i < 6; ++i) printf(exact ? " %a" : " %.6g", u[i]);
        printf(" %s", names[status]);
        if (second) for (int i = 0; i < 6; ++i) printf(exact ? " %a" : " %.6g", qdot[i]);
        printf("\n");
        for (int j = 1; j <= p.substeps; ++j) {        /* the body, the twist held one period: in view? */
            double zeta_j[7];
            if (second) nav_se3_held_rate(H, qdot, u, T * j / p.substeps, next, qdot_next);
            else nav_se3_held(H, u, T * j / p.substeps, next);
            if (!camera(&work, target, next, zeta_j)) {
                printf("left the view at frame %ld\n", k);
                return 1;
            }
        }
        nav_orthonormalize(next);
        memcpy(H, next, sizeof H);
        if (second) memcpy(qdot, qdot_next, sizeof qdot);
        error = nav_se3_error(H, goal, p.radius);
    }
    int done = error <= tol && !(second && speed(qdot, p.radius) > tol);
    printf("%s after %ld frames (%g s): pose error %.3g (rotation in radians, translation in sphere radii)\n",
           done ? "converged" : "not converged", k, k * T, error);
    return done ? 0 : 1;
}
