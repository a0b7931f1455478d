/* The SE(3) image servo: from frames of the sphere target to the twist to hold until the next frame (servo.h,
 * nav_se3_servo_*).  What navservo's Python ImageServo on an SE3Controller and compare-se3's sampled loop run. */
#include <string.h>
#include "servo.h"

#define OPT(name) (s->opt.name)

/* Whether the model's pose H is in V. */
static int sees(nav_work *work, const double *model, const double *H)
{
    double zeta[7], visible;
    nav_call(work, navservo_se3_image, H, model, NULL, zeta, &visible, NULL, NULL);
    return visible > 0.5;
}

/* The problem the loop's functions read, pointing into the servo. */
static nav_se3_problem problem(const nav_se3_servo *s)
{
    return (nav_se3_problem){.o = &s->opt, .truth = s->model, .model = s->model, .model_goal = s->model_goal,
                             .goal_input = s->goal_input, .taught = s->taught};
}

int nav_se3_servo_setup(nav_se3_servo *s, const nav_se3_loop_options *o, const double *model,
                        const double *model_goal, const double *goal_input, const double *taught)
{
    if (nav_se3_check(o)) return NAV_SE3_SERVO_E_OPTIONS;
    memset(s, 0, sizeof *s);
    s->opt = *o;
    memcpy(s->model, model, sizeof s->model);
    memcpy(s->model_goal, model_goal, sizeof s->model_goal);
    memcpy(s->goal_input, goal_input, sizeof s->goal_input);
    memcpy(s->taught, taught, sizeof s->taught);
    nav_se3_servo_reset(s);
    return 0;
}

static int unit(const double *v) { return fabs(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] - 1) <= 1e-9; }

int nav_se3_servo_init(nav_se3_servo *s, const nav_se3_servo_params *p)
{
    if (!(isfinite(p->focal_length) && p->focal_length > 0 && p->half_angle > 0 && p->half_angle < M_PI / 2))
        return NAV_SERVO_E_CAMERA;
    int finite = isfinite(p->radius);
    for (int i = 0; i < 3; ++i) finite = finite && isfinite(p->point[i]) && isfinite(p->tangent[i]);
    double dot = p->point[0] * p->tangent[0] + p->point[1] * p->tangent[1] + p->point[2] * p->tangent[2];
    if (!(finite && p->radius > 0 && unit(p->point) && unit(p->tangent) && fabs(dot) <= 1e-9))
        return NAV_SE3_SERVO_E_TARGET;
    if (!((unsigned)p->law < NAV_N_SE3_LAW)) return NAV_SERVO_E_LAW;
    if (!(isfinite(p->gain) && p->gain > 0)) return NAV_SERVO_E_GAIN;
    if (!(isfinite(p->vmax) && p->vmax >= 0 && isfinite(p->wmax) && p->wmax >= 0)) return NAV_SE3_SERVO_E_LIMIT;
    if (!(isfinite(p->rate) && p->rate > 0 && isfinite(1 / p->rate) && p->substeps >= 1
          && p->substeps <= NAV_MAX_SUBSTEPS))
        return NAV_SERVO_E_RATE;
    if (p->delay < 0 || p->delay > NAV_SERVO_MAX_DELAY) return NAV_SERVO_E_DELAY;
    if (!((unsigned)p->estimator < NAV_N_ESTIMATOR)) return NAV_SERVO_E_ESTIMATOR;
    if (!(isfinite(p->noise) && (p->estimator == NAV_ESTIMATOR_EKF ? p->noise > 0 : p->noise >= 0)))
        return NAV_SERVO_E_NOISE;
    int second = p->plant == NAV_PLANT_SECOND_ORDER;
    if (!(p->plant == NAV_PLANT_FIRST_ORDER || (second && p->law == NAV_SE3_LAW_NF && isfinite(p->damping)
                                                 && p->damping > 0 && p->vmax == 0 && p->wmax == 0)))
        return NAV_SE3_SERVO_E_PLANT;
    for (int i = 0; i < 7; ++i) if (!isfinite(p->goal_image[i])) return NAV_SE3_SERVO_E_GOAL;
    double model[NAV_SE3_TARGET] = {p->focal_length, p->half_angle, p->radius, p->point[0], p->point[1], p->point[2],
                                    p->tangent[0], p->tangent[1], p->tangent[2]};
    nav_se3_loop_options o = {.law = p->law, .estimator = p->estimator, .hold = 1 / p->rate, .delay = p->delay,
                              .filter_noise = p->estimator == NAV_ESTIMATOR_EKF ? p->noise : 1,
                              .motion_error = NAV_SE3_MOTION_ERROR, .memory = NAV_SE3_MEMORY, .substeps = p->substeps,
                              .vmax = p->vmax, .wmax = p->wmax};
    /* the goal as the model reads the goal image: its model coordinates mu* and their pose */
    double goal_input[NAV_SE3_GOAL], model_goal[NAV_SE3_POSE];
    nav_call(&s->work, navservo_se3_model_from_image, p->goal_image, model, NULL, goal_input, NULL, NULL, NULL);
    nav_call(&s->work, navservo_se3_pose_from_model, goal_input, model, NULL, model_goal, NULL, NULL, NULL);
    goal_input[7] = p->gain;
    for (int i = 0; i < NAV_SE3_POSE; ++i) if (!isfinite(model_goal[i])) return NAV_SE3_SERVO_E_GOAL;
    int err = nav_se3_servo_setup(s, &o, model, model_goal, goal_input, p->goal_image);
    if (err) return err;
    s->second_order = second;
    memcpy(s->goal2, goal_input, sizeof goal_input);
    s->goal2[NAV_SE3_GOAL] = second ? p->damping : 0;
    return 0;
}

void nav_se3_servo_reset(nav_se3_servo *s)
{
    s->filter = (nav_se3_filter){.noise = OPT(filter_noise), .motion_error = OPT(motion_error), .memory = OPT(memory)};
    s->have_pose = 0;
    memset(s->held, 0, sizeof s->held);
    s->t = NAN;
    s->frames = 0;
}

int nav_se3_servo_step(nav_se3_servo *s, const double *zeta, double t, const double *twist, double *u)
{
    if (zeta) for (int i = 0; i < 7; ++i) if (!isfinite(zeta[i])) return NAV_SERVO_E_MEASUREMENT;
    if (!isfinite(t) || (s->frames > 0 && !(t > s->t))) return NAV_SERVO_E_TIME;
    if (!twist != !s->second_order) return NAV_SE3_SERVO_E_TWIST;
    if (twist) for (int i = 0; i < 6; ++i) if (!isfinite(twist[i])) return NAV_SE3_SERVO_E_TWIST;
    nav_se3_problem p = problem(s);
    int delay = (int)OPT(delay), status;
    double T = OPT(hold), Hf[NAV_SE3_POSE], H[NAV_SE3_POSE], moved[NAV_SE3_POSE], command[6];
    /* the pose at the frame's time: the filter's, or this frame's, or the last one's moved along the twist held
     * between the frames (held[delay]: the frame in use is delay periods old) */
    int read;
    if (OPT(estimator) == NAV_ESTIMATOR_EKF) {
        nav_se3_filter_predict(&s->filter, s->held[delay], T);
        read = zeta && nav_se3_filter_update(&s->filter, &s->work, s->model, zeta);
        memcpy(Hf, s->filter.H, sizeof Hf);
        s->have_pose = s->filter.has;
    } else {
        read = zeta && nav_se3_read(&s->work, &p, zeta, Hf);
        if (read) s->have_pose = 1;
        else if (s->have_pose) nav_se3_held(s->pose_at_frame, s->held[delay], T, Hf);
    }
    if (!s->have_pose) {
        memset(command, 0, sizeof command);
        status = NAV_SERVO_WAITING;
    } else {
        memcpy(s->pose_at_frame, Hf, sizeof Hf);
        memcpy(H, Hf, sizeof H);
        for (int j = delay - 1; j >= 0; --j) {           /* the twists held since that frame, oldest first */
            nav_se3_held(H, s->held[j], T, moved);
            memcpy(H, moved, sizeof H);
        }
        memcpy(s->pose, H, sizeof H);
        int defined;
        if (s->second_order) defined = nav_se3_rate(&s->work, &p, s->goal2, H, twist, T, command) >= 0;
        else {            /* the law reads IBVS's features from the frame; a predicted pose's are its model image */
            double shown[7], visible;
            if (read) memcpy(shown, zeta, sizeof shown);
            else nav_call(&s->work, navservo_se3_image, H, s->model, NULL, shown, &visible, NULL, NULL);
            defined = nav_se3_command(&s->work, &p, H, shown, command);
            if (defined && (OPT(law) == NAV_SE3_LAW_NF || OPT(law) == NAV_SE3_LAW_NF_PAPER))
                nav_se3_certify(&s->work, &p, H, T, command);
        }
        if (defined) status = read ? NAV_SERVO_OK : NAV_SERVO_PREDICTED;
        else {                            /* the estimate outside V: wait for frames to bring it back */
            memset(command, 0, sizeof command);
            status = sees(&s->work, s->model, H) ? NAV_SERVO_SINGULAR : NAV_SERVO_UNCERTAIN;
        }
    }
    if (s->second_order && status != NAV_SERVO_OK && status != NAV_SERVO_PREDICTED)
        for (int i = 0; i < 6; ++i) command[i] = -twist[i] / T;      /* no law to follow: brake to rest */
    for (int j = NAV_SERVO_MAX_DELAY; j > 0; --j) memcpy(s->held[j], s->held[j - 1], sizeof s->held[j]);
    if (s->second_order) for (int i = 0; i < 6; ++i) s->held[0][i] = twist[i] + command[i] * T / 2;
    else memcpy(s->held[0], command, sizeof command);
    memcpy(u, command, sizeof command);
    s->t = t;
    s->frames++;
    return status;
}

const double *nav_se3_servo_pose(const nav_se3_servo *s) { return s->have_pose ? s->pose : NULL; }
