/* polygon_example: navservo's polygon servo (runtime/c/servo.h, nav_polygon_servo_*) bringing the demo's
 * triangle to its goal through a simulated camera with per-edge detections, in plain C (libm only).
 *
 * Built by the project's CMake into build/ (which git ignores), from the repository root:
 *
 *   cmake -S . -B build && cmake --build build
 *
 * or against an installed libnavservo (cmake --install build --prefix P; PKG_CONFIG_PATH=P/lib/pkgconfig):
 *
 *   cc -O2 examples/polygon_example.c $(pkg-config --cflags navservo) $(pkg-config --libs --static navservo)
 *
 *   build/polygon_example                         # 30 Hz, first order, from the demo's start
 *   build/polygon_example --start 2.5 1.0 5.0 --frames 6000
 *
 * The problem is `navservo demo`'s (runtime/demo.py): Camera() (f = 1, half-angle pi/4), the triangle
 * (0, 0), (1, 0), (0.5, 0.8) with features at 0.25, 0.5, 0.75 of each edge, goal edge 0 facing the
 * camera head-on at 4 (Polygon.facing_pose(0, 4.0) = (0, -0.5, 4)), k = 6, the image metric, and the
 * demo's start (demo_problem(): only edge 1 in view, so the servo must switch).  What navservo's
 * Python HybridController computes by search is given here as it computes it, bit
 * for bit (print them with `python -c "from navservo.demo import demo_problem; h, q0 = demo_problem();
 * print(h.subgoals)"`): each other edge's subgoal (its best view of itself and its neighbour toward
 * edge 0, found by a search navservo runs in Python).  Each edge's gain and inertia come from the
 * library's rules at that edge's goal (nav_servo_inertia, nav_servo_gain), and the servo computes the
 * rest itself: the edges' frames, the prepares graph, the domains.
 *
 * The simulated camera senses each edge at the true pose with the same model (navservo_sense); an edge
 * out of view is not detected (the servo gets NULL for it).  The plant is qdot = u, held between frames.
 * Prints "frame t mode z0 z0 z0 z1 z1 z1 z2 z2 z2 u1 u2 u3 status" (nan: not detected; with --exact the
 * numbers in C's hexadecimal %a, which read back bit for bit), a line a frame until the pose is within
 * --tol of the goal (or --frames frames), then a summary: converged or not, the time, the final pose
 * error and the switches.  Exit status 0 if it converged, 1 if not, 2 for bad arguments.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "servo.h"

#define EDGES 3

static void usage(const char *name)
{
    fprintf(stderr, "usage: %s [--frames N] [--start THETA X Y] [--tol E] [--exact]\n", name);
    exit(2);
}

/* The number in argv[i], the value of flag, or a usage error naming the flag. */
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

/* The name of a nav_servo_step status (Python's ImageServo.status). */
static const char *status_name(int status)
{
    static const char *names[] = {NAV_SERVO_NAMES};
    return status >= 0 && status < (int)(sizeof names / sizeof *names) ? names[status] : "?";
}

static void print_number(double v, int exact) { printf(exact ? " %a" : " %.6f", v); }

int main(int argc, char **argv)
{
    nav_polygon_params p = {
        .law = {.focal_length = 1.0, .half_angle = M_PI / 4, .world_in_camera = {0, 0, 0},
                .k = 6.0, .blowup = "rational", .law = NAV_LAW_NF, .metric = NAV_METRIC_IMAGE,
                .damping = 2.0, .umax = 0, .plant = NAV_PLANT_FIRST_ORDER, .rate = 30.0, .delay = 0,
                .estimator = NAV_ESTIMATOR_FRAME, .noise = 0.0, .substeps = 8},
        .n = EDGES,
        .vertices = {{0.0, 0.0}, {1.0, 0.0}, {0.5, 0.8}},
        .feature_fractions = {{0.25, 0.5, 0.75}, {0.25, 0.5, 0.75}, {0.25, 0.5, 0.75}},
        .goal_edge = 0,
        .subgoal = {{0, 0, 0},                                       /* the goal edge's: the goal */
                    {-0x1.5cf8b9f254d98p-1, -0x1.00f228266e16ep+0, 0x1.064c3096726ffp+0},
                    {0x1.5cf8b9f254d97p-1, 0x1.d1244a0971170p-3, 0x1.940b8a80160bep-2}},
        .margin = NAV_POLYGON_MARGIN,
    };
    double q[3] = {-0x1.478894ee19a74p+1, 0x1.e3e46a215a380p-2, 0x1.fc75f29151f85p+0};   /* demo_problem() */
    double tol = 1e-6;
    long frames = 3000;
    int exact = 0;
    for (int i = 1; i < argc; ++i) {
        if (strcmp(argv[i], "--frames") == 0) {
            double v = number(argc, argv, ++i, "--frames");
            if (!(v >= 1 && v <= 1e9 && v == floor(v))) {
                fprintf(stderr, "--frames: must be a whole number from 1 to 10^9, got %s\n", argv[i]);
                return 2;
            }
            frames = (long)v;
        }
        else if (strcmp(argv[i], "--tol") == 0) {
            tol = number(argc, argv, ++i, "--tol");
            if (!(tol > 0)) { fprintf(stderr, "--tol: must be > 0, got %s\n", argv[i]); return 2; }
        }
        else if (strcmp(argv[i], "--exact") == 0) exact = 1;
        else if (strcmp(argv[i], "--start") == 0)
            for (int j = 0; j < 3; ++j) q[j] = number(argc, argv, ++i, "--start");
        else usage(argv[0]);
    }

    /* the goal: edge 0 head-on at distance 4, its middle feature on the optical axis (Polygon.facing_pose) */
    double features[EDGES][3], frame[EDGES][3];
    for (int i = 0; i < EDGES; ++i) nav_polygon_edge(&p.vertices[0][0], EDGES, i, p.feature_fractions[i], features[i], frame[i]);
    {
        double th = frame[0][0], c = cos(-th), s = sin(-th), x = frame[0][1], y = frame[0][2];
        p.goal[0] = -th;
        p.goal[1] = -features[0][1] - (c * x - s * y);
        p.goal[2] = 4.0 - (s * x + c * y);
    }

    /* each edge's law: the inertia and gain rules at that edge's goal (nav_servo_inertia, nav_servo_gain) */
    for (int i = 0; i < EDGES; ++i) {
        nav_servo_params e = p.law;
        memcpy(e.features, features[i], sizeof e.features);
        memcpy(e.edge_frame, frame[i], sizeof e.edge_frame);
        memcpy(e.goal, i == p.goal_edge ? p.goal : p.subgoal[i], sizeof e.goal);
        int rule = nav_servo_inertia(&e, &e.inertia);
        if (rule == 0) rule = nav_servo_gain(&e, &e.gain);
        if (rule != 0) {
            fprintf(stderr, "polygon_example: edge %d: %s\n", i, nav_servo_message(rule));
            return 2;
        }
        p.gain[i] = e.gain, p.inertia[i] = e.inertia;
    }

    static nav_polygon_servo servo;       /* no allocation: the servo is a plain struct */
    int err = nav_polygon_servo_init(&servo, &p);
    if (err != 0) {
        fprintf(stderr, "polygon_example: edge %d: %s\n", servo.bad_edge, nav_polygon_message(err));
        return 2;
    }

    /* The simulated camera: each edge's true image, from the same generated sensor. */
    nav_work work;
    double geometry[EDGES][NAV_SERVO_MAX_INPUT];
    for (int i = 0; i < EDGES; ++i) {
        double raw[11] = {p.law.focal_length, p.law.half_angle, features[i][0], features[i][1], features[i][2],
                          p.law.world_in_camera[0], p.law.world_in_camera[1], p.law.world_in_camera[2],
                          frame[i][0], frame[i][1], frame[i][2]};
        nav_call(&work, navservo_prepare, raw, NULL, NULL, geometry[i], NULL, NULL, NULL);
    }

    double T = 1.0 / p.law.rate, u[3], e = INFINITY, switched[64];
    int switches = 0, mode = -1;          /* the acting edge after the last frame (-1: none yet) */
    long k = 0;
    printf("frame t mode z0 z0 z0 z1 z1 z1 z2 z2 z2 u1 u2 u3 status\n");
    for (; k < frames; ++k) {
        double z[EDGES][3];
        const double *seen[EDGES];
        int any = 0;
        for (int i = 0; i < EDGES; ++i) {
            double v, depth[3], vis;
            nav_call(&work, navservo_sense, q, geometry[i], NULL, z[i], &v, depth, &vis);
            seen[i] = vis > 0.5 ? z[i] : NULL;   /* the detector: an edge out of view is not seen */
            any |= seen[i] != NULL;
        }
        if (!any) {
            fprintf(stderr, "polygon_example: no edge is in view at (%g, %g, %g)\n", q[0], q[1], q[2]);
            return 2;
        }
        int status = nav_polygon_servo_step(&servo, seen, k * T, NULL, u);
        if (status < 0) {
            fprintf(stderr, "polygon_example: %s\n", nav_polygon_message(status));
            return 2;
        }
        if (mode >= 0 && nav_polygon_servo_mode(&servo) != mode) {
            if (switches < 64) switched[switches] = k * T;
            ++switches;
        }
        mode = nav_polygon_servo_mode(&servo);
        printf("%ld", k);
        print_number(k * T, exact);
        printf(" %d", mode);
        for (int i = 0; i < EDGES; ++i) for (int j = 0; j < 3; ++j) print_number(seen[i] ? z[i][j] : NAN, exact);
        for (int j = 0; j < 3; ++j) print_number(u[j], exact);
        printf(" %s\n", status_name(status));
        for (int i = 0; i < 3; ++i) q[i] += T * u[i];   /* the plant: qdot = u, held one period */
        e = sqrt((q[0] - p.goal[0]) * (q[0] - p.goal[0]) + (q[1] - p.goal[1]) * (q[1] - p.goal[1])
                 + (q[2] - p.goal[2]) * (q[2] - p.goal[2]));
        if (e <= tol && mode == p.goal_edge) { ++k; break; }
    }
    int converged = e <= tol && mode == p.goal_edge;
    printf("%s after %ld frames (%g s): q = (%.9f, %.9f, %.9f), |q - q*| = %.3g, acting edge %d, %d switch%s",
           converged ? "converged" : "not converged", k, k * T, q[0], q[1], q[2], e, mode, switches,
           switches == 1 ? "" : "es");
    for (int i = 0; i < switches && i < 64; ++i) printf("%s%.4f s", i ? ", " : " at ", switched[i]);
    printf("\n");
    return converged ? 0 : 1;
}
