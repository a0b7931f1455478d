/* unicycle_example: navservo's image servo driving a simulated differential-drive base (a unicycle) whose
 * camera rides on it, in plain C (see runtime/c/servo.h).
 *
 * Built by the project's CMake into build/ (which git ignores), from the repository root:
 *
 *   cmake -S . -B build && cmake --build build
 *   build/unicycle_example                           # 30 Hz, from q = (0.1, 0.3, 4.0) toward q* = (0, 0, 3)
 *   build/unicycle_example --camera fixed --mount 0.1 0.0 -0.2 --start 0.2 0.5 3.5 --frames 900
 *   build/unicycle_example --law nf-down             # the projected gradient alone: it stops short
 *
 * The problem is navservo's default edge (Camera(), Edge(), EdgeController(camera, edge, (0, 0, 3)), k = 6, the
 * image metric; the gain and inertia by the rules, nav_servo_inertia and nav_servo_gain), the landmark's
 * pose q in the camera frame as everywhere in navservo.  The servo's command is (v, omega): the base's forward
 * speed along its +y axis and its turn rate; the simulated base runs the exact arc of each command held a
 * period (the generated navservo_unicycle_hold_onboard or _fixed, as the servo's model does), with the camera
 * on the base at --mount (theta, x, y: the camera frame in the base frame), or fixed and the edge on the base
 * (--camera fixed, --mount the body's frame in the base frame).  In Python: nv.ImageServo(ctrl, 30,
 * plant="unicycle", camera=..., mount=...) with navservo.unicycle.hold, bit for bit.
 *
 * Prints "frame t z1 z2 z3 v omega status mode", a line a frame (with --exact the numbers in C's hexadecimal
 * %a; mode the hybrid's, down or across, that gave the command), then where the base ended and whether it
 * converged (|q - q*| <= 1e-3).  The law (--law nf, the default) is the hybrid: down the navigation function's
 * gradient projected on the admissible directions, and across its level sets onto the goal's stable manifold,
 * keeping the edge in view.  --law nf-down is the projected gradient alone, which stops where the gradient is
 * normal to the admissible directions, short of the goal from most starts (docs/unicycle.md).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "servo.h"

static void usage(const char *name)
{
    fprintf(stderr, "usage: %s [--rate HZ] [--frames N] [--start THETA X Y] [--camera onboard|fixed]"
                    " [--mount THETA X Y] [--law nf|nf-down] [--exact]\n", name);
    exit(2);
}

/* The finite number in argv[i], or a usage error naming the flag. */
static double number(int argc, char **argv, int i, const char *flag)
{
    char *end;
    if (i >= argc) usage(argv[0]);
    double v = strtod(argv[i], &end);
    if (end == argv[i] || *end != '\0' || !isfinite(v)) {
        fprintf(stderr, "%s: not a finite number: %s\n", flag, argv[i]);
        exit(2);
    }
    return v;
}

static const char *status_name(int status)
{
    static const char *names[] = {NAV_SERVO_NAMES};
    return status >= 0 && status < (int)(sizeof names / sizeof *names) ? names[status] : "?";
}

int main(int argc, char **argv)
{
    nav_servo_params p = {
        .focal_length = 1.0, .half_angle = M_PI / 4, .world_in_camera = {0, 0, 0},
        .features = {-0.5, 0.0, 0.5}, .edge_frame = {0, 0, 0},
        .goal = {0.0, 0.0, 3.0}, .k = 6.0, .blowup = "rational",
        .law = NAV_LAW_NF, .metric = NAV_METRIC_IMAGE, .damping = 0, .umax = 0,
        .plant = NAV_PLANT_UNICYCLE, .rate = 30.0, .delay = 0,
        .estimator = NAV_ESTIMATOR_FRAME, .noise = 0.0, .substeps = 8,
        .camera = NAV_VIEW_ONBOARD, .mount = {0, 0, 0},
    };
    double q[3] = {0.1, 0.3, 4.0};
    long frames = 600;
    int exact = 0;
    for (int i = 1; i < argc; ++i) {
        const char *flag = argv[i];
        if (strcmp(flag, "--rate") == 0) p.rate = number(argc, argv, ++i, flag);
        else if (strcmp(argv[i], "--frames") == 0) {
            double n = number(argc, argv, ++i, flag);
            if (!(n >= 0 && n <= 1e9 && n == floor(n))) {
                fprintf(stderr, "--frames: must be a whole number from 0 to 1e9, got %s\n", argv[i]);
                return 2;
            }
            frames = (long)n;
        }
        else if (strcmp(argv[i], "--start") == 0) for (int j = 0; j < 3; ++j) q[j] = number(argc, argv, ++i, flag);
        else if (strcmp(argv[i], "--mount") == 0) for (int j = 0; j < 3; ++j) p.mount[j] = number(argc, argv, ++i, flag);
        else if (strcmp(argv[i], "--camera") == 0) {
            if (++i >= argc) usage(argv[0]);
            if (strcmp(argv[i], "onboard") == 0) p.camera = NAV_VIEW_ONBOARD;
            else if (strcmp(argv[i], "fixed") == 0) p.camera = NAV_VIEW_FIXED;
            else {
                fprintf(stderr, "--camera: must be onboard or fixed, got %s\n", argv[i]);
                return 2;
            }
        }
        else if (strcmp(argv[i], "--law") == 0) {
            if (++i >= argc) usage(argv[0]);
            if (strcmp(argv[i], "nf") == 0) p.law = NAV_LAW_NF;
            else if (strcmp(argv[i], "nf-down") == 0) p.law = NAV_LAW_NF_DOWN;
            else {
                fprintf(stderr, "--law: must be nf or nf-down, got %s\n", argv[i]);
                return 2;
            }
        }
        else if (strcmp(argv[i], "--exact") == 0) exact = 1;
        else usage(argv[0]);
    }
    static nav_servo servo;
    int err = nav_servo_inertia(&p, &p.inertia);
    if (err == 0) err = nav_servo_gain(&p, &p.gain);
    if (err == 0) err = nav_servo_init(&servo, &p);
    if (err != 0) {
        fprintf(stderr, "unicycle_example: %s\n", nav_servo_message(err));
        return 2;
    }

    /* The simulated camera and base: the true image and the exact arc, from the same generated functions. */
    nav_work work;
    double raw[11] = {p.focal_length, p.half_angle, p.features[0], p.features[1], p.features[2],
                      p.world_in_camera[0], p.world_in_camera[1], p.world_in_camera[2],
                      p.edge_frame[0], p.edge_frame[1], p.edge_frame[2]};
    double geometry[NAV_SERVO_MAX_INPUT], T = 1.0 / p.rate, z[3], u[3], v, depth[3], vis;
    nav_fn arc = p.camera == NAV_VIEW_ONBOARD ? navservo_unicycle_hold_onboard : navservo_unicycle_hold_fixed;
    nav_call(&work, navservo_prepare, raw, NULL, NULL, geometry, NULL, NULL, NULL);
    nav_call(&work, navservo_sense, q, geometry, NULL, z, &v, depth, &vis);
    if (!(vis > 0.5)) {
        fprintf(stderr, "--start: the edge is not in view at (%g, %g, %g)\n", q[0], q[1], q[2]);
        return 2;
    }
    static const char *modes[] = {NAV_MODE_NAMES};
    printf("frame t z1 z2 z3 v omega status mode\n");
    for (long k = 0; k < frames; ++k) {
        nav_call(&work, navservo_sense, q, geometry, NULL, z, &v, depth, &vis);
        if (!(vis > 0.5)) {
            printf("left the view at frame %ld\n", k);
            return 1;
        }
        int mode = nav_servo_law_mode(&servo);    /* the mode this frame's command is computed in */
        int status = nav_servo_step(&servo, z, k * T, NULL, u);
        if (status < 0) {
            fprintf(stderr, "unicycle_example: %s\n", nav_servo_message(status));
            return 2;
        }
        printf(exact ? "%ld %a %a %a %a %a %a %s %s\n" : "%ld %.6f %.6f %.6f %.6f %.6f %.6f %s %s\n", k, k * T, z[0],
               z[1], z[2], u[0], u[1], status_name(status), modes[mode]);
        double held[6] = {p.mount[0], p.mount[1], p.mount[2], u[0], u[1], T}, next[3];
        nav_call(&work, arc, q, geometry, held, next, NULL, NULL, NULL);   /* the base: (v, omega) held a period */
        memcpy(q, next, sizeof q);
    }
    double e = sqrt((q[0] - p.goal[0]) * (q[0] - p.goal[0]) + (q[1] - p.goal[1]) * (q[1] - p.goal[1])
                    + (q[2] - p.goal[2]) * (q[2] - p.goal[2]));
    printf("after %ld frames (%g s): q = (%.9f, %.9f, %.9f), |q - q*| = %.3g: %s\n", frames, frames * T, q[0], q[1],
           q[2], e, e <= 1e-3 ? "converged" : "not converged");
    return 0;
}
