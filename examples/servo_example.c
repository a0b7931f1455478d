/* servo_example: navservo's image servo closing a loop around a simulated camera and plant, in
 * plain C (the servo needs libm and nothing else; see runtime/c/servo.h).
 *
 * Built by the project's CMake into build/ (which git ignores), from the repository root:
 *
 *   cmake -S . -B build && cmake --build build
 *
 * or against an installed libnavservo (cmake --install build --prefix P; PKG_CONFIG_PATH=P/lib/pkgconfig):
 *
 *   cc -O2 examples/servo_example.c $(pkg-config --cflags navservo) $(pkg-config --libs --static navservo)
 *
 *   build/servo_example                              # 30 Hz, from q = (0.3, 0.8, 4.0) to q* = (0, 0, 3)
 *   build/servo_example --rate 5 --delay 2 --start 0.3 0.8 4.0 --frames 300
 *   build/servo_example --noise 0.01 --seed 3        # image noise sigma: the filter (estimator EKF)
 *   build/servo_example --goal 0.2 -0.5 2.5          # another goal: the rules choose its gain and inertia
 *
 * The problem is navservo's default edge: Camera() (f = 1, half-angle pi/4), Edge() (features -0.5,
 * 0, 0.5), EdgeController(camera, edge, goal) with the goal q* = (0, 0, 3) or --goal, k = 6 and the image
 * metric; --inertia defaults to the inertia rule's (nav_servo_inertia) and --gain to the gain rule's at the
 * rate (nav_servo_gain, with that inertia): ctrl.inertia and ctrl.sampled_gain(rate) in Python, which is
 * ctrl.gain but below the goal's fastest local rate (5.31 frames a second for (0, 0, 3)).
 * The simulated camera sees the true pose with the same model; the plant is qdot = u, the command
 * held between frames.  A frame reaches the servo --delay frames after it is taken.  With --noise
 * the camera adds Gaussian noise of that sigma to each feature (seeded by --seed), a frame that is
 * not an ordered triple inside the image is not detected (the servo gets NULL), and the servo runs
 * its filter with that sigma.
 *
 * Prints that header, "frame t z1 z2 z3 u1 u2 u3 status", then a line a frame (the status by its
 * name: ok, predicted, waiting, singular, uncertain; with --exact the numbers in C's hexadecimal %a,
 * which read back bit for bit), then where the body ended.  --delay and --frames take whole numbers.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "servo.h"

static void usage(const char *name)
{
    fprintf(stderr, "usage: %s [--rate HZ] [--delay FRAMES] [--frames N] [--start THETA X Y] [--goal THETA X Y]"
                    " [--gain G] [--inertia M] [--noise SIGMA] [--seed S] [--exact]\n", name);
    exit(2);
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

/* The whole number in argv[i], from lo to hi, or a usage error naming the flag (no fraction is dropped). */
static long whole(int argc, char **argv, int i, long lo, long hi)
{
    double v = number(argc, argv, i);
    if (!(v >= lo && v <= hi && v == floor(v))) {
        fprintf(stderr, "%s: must be a whole number from %ld to %ld, got %s\n", argv[i - 1], lo, hi, argv[i]);
        exit(2);
    }
    return (long)v;
}

/* The name of a nav_servo_step status (Python's ImageServo.status). */
static const char *status_name(int status)
{
    static const char *names[] = {NAV_SERVO_NAMES};
    return status >= 0 && status < (int)(sizeof names / sizeof *names) ? names[status] : "?";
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

int main(int argc, char **argv)
{
    nav_servo_params p = {
        .focal_length = 1.0, .half_angle = M_PI / 4, .world_in_camera = {0, 0, 0},
        .features = {-0.5, 0.0, 0.5}, .edge_frame = {0, 0, 0},
        .goal = {0.0, 0.0, 3.0}, .k = 6.0, .blowup = "rational",
        .law = NAV_LAW_NF, .metric = NAV_METRIC_IMAGE,
        .damping = 2.0, .umax = 0,                                /* gain, inertia: the rules' (below) */
        .plant = NAV_PLANT_FIRST_ORDER, .rate = 30.0, .delay = 0,
        .estimator = NAV_ESTIMATOR_FRAME, .noise = 0.0, .substeps = 8,
    };
    double q[3] = {0.3, 0.8, 4.0};
    long frames = 600;
    int exact = 0, gain_given = 0, inertia_given = 0;
    unsigned long long rng = 1;
    for (int i = 1; i < argc; ++i) {
        if (strcmp(argv[i], "--rate") == 0) p.rate = number(argc, argv, ++i);
        else if (strcmp(argv[i], "--delay") == 0) p.delay = (int)whole(argc, argv, ++i, 0, NAV_SERVO_MAX_DELAY);
        else if (strcmp(argv[i], "--frames") == 0) frames = whole(argc, argv, ++i, 0, 1000000000L);
        else if (strcmp(argv[i], "--gain") == 0) p.gain = number(argc, argv, ++i), gain_given = 1;
        else if (strcmp(argv[i], "--inertia") == 0) p.inertia = number(argc, argv, ++i), inertia_given = 1;
        else if (strcmp(argv[i], "--noise") == 0) p.noise = number(argc, argv, ++i);
        else if (strcmp(argv[i], "--seed") == 0) {
            double seed = number(argc, argv, ++i);
            if (!(seed >= 0 && seed < 0x1p63 && seed == floor(seed))) {
                fprintf(stderr, "--seed: must be a whole number from 0 to 2^63, got %s\n", argv[i]);
                return 2;
            }
            rng = (unsigned long long)seed + 1;
        }
        else if (strcmp(argv[i], "--exact") == 0) exact = 1;
        else if (strcmp(argv[i], "--start") == 0) for (int j = 0; j < 3; ++j) q[j] = number(argc, argv, ++i);
        else if (strcmp(argv[i], "--goal") == 0) for (int j = 0; j < 3; ++j) p.goal[j] = number(argc, argv, ++i);
        else usage(argv[0]);
    }
    int err = 0;                          /* the rules, unless given: the inertia first, the gain with it */
    if (!inertia_given) err = nav_servo_inertia(&p, &p.inertia);
    if (err == 0 && !gain_given) err = nav_servo_gain(&p, &p.gain);
    if (err != 0) {
        fprintf(stderr, "servo_example: %s\n", nav_servo_message(err));
        return 2;
    }

    if (p.noise > 0) p.estimator = NAV_ESTIMATOR_EKF;
    static nav_servo servo;               /* no allocation: the servo is a plain struct */
    err = nav_servo_init(&servo, &p);
    if (err != 0) {
        fprintf(stderr, "servo_example: %s\n", nav_servo_message(err));
        return 2;
    }

    /* The simulated camera: the true image of the pose, from the same generated sensor. */
    nav_work work;
    double raw[11] = {p.focal_length, p.half_angle, p.features[0], p.features[1], p.features[2],
                      p.world_in_camera[0], p.world_in_camera[1], p.world_in_camera[2],
                      p.edge_frame[0], p.edge_frame[1], p.edge_frame[2]};
    double geometry[NAV_SERVO_MAX_INPUT], taken[NAV_SERVO_MAX_DELAY + 1][3];
    int seen[NAV_SERVO_MAX_DELAY + 1] = {0};
    nav_call(&work, navservo_prepare, raw, NULL, NULL, geometry, NULL, NULL, NULL);

    double T = 1.0 / p.rate, u[3];
    {
        double v, depth[3], vis;
        nav_call(&work, navservo_sense, q, geometry, NULL, taken[0], &v, depth, &vis);
        if (!(vis > 0.5)) {
            fprintf(stderr, "--start: the edge is not in view at (%g, %g, %g)\n", q[0], q[1], q[2]);
            return 2;
        }
    }
    printf("frame t z1 z2 z3 u1 u2 u3 status\n");
    for (long k = 0; k < frames; ++k) {
        double v, depth[3], vis;
        for (int j = p.delay; j > 0; --j) {        /* the camera's latency: frames in flight */
            memcpy(taken[j], taken[j - 1], sizeof taken[j]);
            seen[j] = seen[j - 1];
        }
        nav_call(&work, navservo_sense, q, geometry, NULL, taken[0], &v, depth, &vis);
        if (!(vis > 0.5)) {
            printf("left the view at frame %ld\n", k);
            return 1;
        }
        double *zn = taken[0], edge = p.focal_length * tan(p.half_angle);
        for (int i = 0; i < 3 && p.noise > 0; ++i) zn[i] += p.noise * normal(&rng);
        seen[0] = -edge < zn[0] && zn[0] < zn[1] && zn[1] < zn[2] && zn[2] < edge;   /* the detector */
        const double *z = k >= p.delay && seen[p.delay] ? taken[p.delay] : NULL;
        int status = nav_servo_step(&servo, z, (k - p.delay) * T, NULL, u);
        if (status < 0) {
            fprintf(stderr, "servo_example: %s\n", nav_servo_message(status));
            return 2;
        }
        const double *zp = z ? z : (const double[3]){NAN, NAN, NAN};
        if (exact)
            printf("%ld %a %a %a %a %a %a %a %s\n", k, k * T, zp[0], zp[1], zp[2], u[0], u[1], u[2],
                   status_name(status));
        else
            printf("%ld %.6f %.6f %.6f %.6f %.6f %.6f %.6f %s\n", k, k * T, zp[0], zp[1], zp[2], u[0], u[1], u[2],
                   status_name(status));
        for (int i = 0; i < 3; ++i) q[i] += T * u[i];   /* the plant: qdot = u, held one period */
    }
    double e = sqrt((q[0] - p.goal[0]) * (q[0] - p.goal[0]) + (q[1] - p.goal[1]) * (q[1] - p.goal[1])
                    + (q[2] - p.goal[2]) * (q[2] - p.goal[2]));
    printf("after %ld frames (%g s): q = (%.9f, %.9f, %.9f), |q - q*| = %.3g\n", frames, frames * T, q[0], q[1],
           q[2], e);
    return 0;
}
