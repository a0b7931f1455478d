"""Every enumeration the compiled code shares with Python, declared once.

``navservo generate`` renders these into ``generated/navservo_enums.h``: a typed C enumeration
per list (``nav_plant_kind``, constants ``NAV_PLANT_SECOND_ORDER``, ...), the counts, the option structs
(``nav_sim_options``, ...: typed members, filled by name from Python), and X-macro lists
(``NAV_LAWS(X)``) from which the hand-written C in ``runtime/c/`` builds its tables of
laws, estimators and plants.  The extension reports the lists it was compiled with
(``_ext.ENUMS``), and a test checks they equal these.  This module is pure data: it
imports nothing, so the derivation can read it without the compiled extension.

To add a law: one C function ``law_<name>`` in ``runtime/c/laws.c`` (name with ``_`` for
``-``) and one entry in ``LAWS``; likewise ``estimate_<name>`` in ``runtime/c/estimators.c``
and ``ESTIMATORS``, and ``plant_<name>_flow`` / ``plant_<name>_hold`` in
``runtime/c/plants.c`` and ``PLANTS``.  Then ``navservo generate`` and a rebuild.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Law:
    """A servo law of the camera loop, with its gains: u = -gain e (first order), tau = -gain e
    - damping qdot + b (second order), e the law's error signal and b its acceleration
    feedforward (zero but for image-space laws), computed by C ``law_<name>``.  gain None: the
    controller's own gain (its gain rule: the slowest local rate at the goal is 1); k None: the
    problem's exponent of phi; plants: the plants it drives (the unicycle's laws command (v, omega))."""

    name: str
    gain: float | None
    damping: float
    description: str
    k: float | None = None
    plants: tuple = ("first-order", "second-order")


#: How a run ends: the ``reason`` code of every compiled loop's results, by position.
#: "stopped" and "no progress" are the camera loop's (sampled): at rest waiting for frames longer than its
#: stop_after, or over a progress_window the least pose error did not fall, or fell at a rate that would
#: reach the tolerance only after the time limit.
END_REASONS = ("converged", "time limit", "step limit", "left view", "stalled", "singular", "diverged", "stopped",
               "no progress")
#: What the image servo's step reports (C: nav_servo_step's non-negative codes NAV_SERVO_OK, ...; Python:
#: ImageServo.status), by position: the command of this frame; no usable frame, so the command at the pose
#: predicted from the last one; no usable frame yet, stopped; the law's matrix singular here, stopped; the
#: filter's estimate too uncertain to certify a move, stopped while frames of the body at rest shrink it.
SERVO_STATUSES = ("ok", "predicted", "waiting", "singular", "uncertain")
#: The plants, by position (C: plant_first_order_*, plant_second_order_*, plant_unicycle_*, ...).
PLANTS = ("first-order", "second-order", "unicycle", "unicycle-second-order")
#: Each plant's velocity state (what a Trajectory's qdot holds; () for a first-order plant) and command, by
#: name: the planar body's qdot and its velocity or torque; the unicycle's (v, omega); the second-order base's
#: (v, omega) driven by (force, torque).
PLANT_COLUMNS = {"first-order": ((), ("u1", "u2", "u3")),
                 "second-order": (("theta_dot", "x_dot", "y_dot"), ("u1", "u2", "u3")),
                 "unicycle": ((), ("v", "omega")),
                 "unicycle-second-order": (("v", "omega"), ("force", "torque"))}
#: The plants with a velocity state (their law has a damping K_d).
SECOND_ORDER_PLANTS = tuple(plant for plant, (state, _) in PLANT_COLUMNS.items() if state)
#: Each plant's command size.
PLANT_INPUTS = {plant: len(columns[1]) for plant, columns in PLANT_COLUMNS.items()}
#: The differential-drive bases: kinematic (velocity inputs), and with mass and rotational inertia.
UNICYCLES = ("unicycle", "unicycle-second-order")
#: The fully actuated plants: those the robot serves and the comparison runs by default.
SERVO_PLANTS = PLANTS[:2]
#: The plants the image servo and the comparison's camera loop serve (C: nav_servo_serves): those, and the
#: kinematic unicycle.
IMAGE_SERVO_PLANTS = (*SERVO_PLANTS, "unicycle")
#: Where the unicycle's camera is, by position: riding on the base (the body fixed in the world), or fixed
#: (the body rides on the base).  C: the generated navservo_unicycle_onboard, navservo_unicycle_fixed.
VIEWS = ("onboard", "fixed")
#: The simulator's law of the kinematic unicycle (Options.unicycle_law), by position: the hybrid after Lopes &
#: Koditschek (across the level sets of phi to the goal's stable manifold, then down), or the projected gradient
#: alone ("down": it stops wherever grad phi is normal to the admissible plane).
UNICYCLE_LAWS = ("hybrid", "down")
#: The hybrid's modes, by position (a Trajectory's law_mode): down the projected gradient; across, along a level set.
UNICYCLE_MODES = ("down", "across")
#: The simulator's clocks for the navigation-function flow, by position.
FLOWS = ("barrier", "exact")
#: The metrics M of the navigation-function law u = -gain M grad phi, by position: the paper's
#: M = I, and the image metric M = G^-1, G = L^T L + m S with L = dz/dq (LAWS' "nf").
METRICS = ("identity", "image")
#: The laws of the camera loop, by position (C: law_nf, law_ibvs_current, ...).
LAWS = (
    Law("nf", None, 2.0, "navservo's navigation-function law in the controller's metric; the image metric "
        "(default): u = -G^-1 L^T grad_z phi / (1 - phi) at the estimated pose, G = L^T L + m S, L = dz/dq, "
        "S = diag(1, 1/l^2, 1/l^2), so that nearly z' = -grad_z phi / (1 - phi); second order the damped "
        "mechanical system of kinetic energy q'^T G q'/2 on the barrier potential -log(1 - phi); the unicycle's "
        "(v, omega) = -(B^T G B)^-1 B^T grad phi / (1 - phi), the metric gradient projected on its admissible "
        "directions (q' = B(q) (v, omega)), run as the hybrid (down that, and across the level sets of phi to the "
        "goal's stable manifold)", plants=("first-order", "second-order", "unicycle")),
    Law("nf-paper", 1.0, 1.0, "the paper's navigation function (M = I, k = 4), u = -grad phi / (1 - phi) at "
        "the estimated pose (tau = the same - K_d qdot second order)", k=4.0),
    Law("ibvs-current", 1.0, 2.0, "IBVS, u = -L^-1 (z - z*), L at the estimated pose; the unicycle's (v, omega) = "
        "-(L B)^+ (z - z*), what a user tries first", plants=("first-order", "second-order", "unicycle")),
    Law("ibvs-desired", 1.0, 2.0, "IBVS, u = -L*^-1 (z - z*), L at the goal"),
    Law("ibvs-mean", 1.0, 2.0, "IBVS, u = -((L + L*)/2)^-1 (z - z*)"),
    Law("pbvs", 1.0, 2.0, "PBVS, u = -(q^ - q^*), the pose from c^-1 of the image"),
    Law("polar", 1.0, 0.0, "the unicycle's polar-coordinates posture law (Aicardi, Casalino, Bicchi & Balestrino "
        "1995; Corke's \"driving to a pose\"): v = k_rho rho, omega = k_alpha alpha + k_beta beta (reversing where "
        "the goal is behind) on the base's posture from c^-1 of the image, gains POLAR_GAINS",
        plants=("unicycle",)),
    Law("nf-down", None, 2.0, "the unicycle's projected gradient alone, nf's mode down (the simulator's "
        "unicycle_law \"down\"): it keeps phi from rising but stops wherever grad phi is normal to the admissible "
        "directions (Lopes & Koditschek 2003)", plants=("unicycle",)),
)
#: The polar law's (k_rho, k_alpha, k_beta), per second: Corke's, with k_rho > 0, k_beta < 0, k_alpha > k_rho.
POLAR_GAINS = (3.0, 8.0, -1.5)
#: How the camera loop estimates the pose from a measured image (C: estimate_frame, ...).
ESTIMATORS = ("frame", "ekf")
#: The SE(3) camera loop's laws (compare-se3; C: se3_loop.c), by position: navservo's first-order law on the
#: sphere target's model space, the same phi with the identity metric, IBVS on the six image features
#: (s, beta, m, the tangent's image angle) with L at the estimated pose, at the goal or their mean, and PBVS.
SE3_LAWS = ("nf", "nf-paper", "ibvs-current", "ibvs-desired", "ibvs-mean", "pbvs")

@dataclass(frozen=True)
class Field:
    """One member of an options struct the compiled code reads: its name (the C member's too), its
    type ("double", "long", "bool", or an enumeration of ``enumerations()`` by its lower-case prefix,
    read as its names: "plant" is one of PLANTS) and its meaning."""

    name: str
    type: str
    doc: str


@dataclass(frozen=True)
class Options:
    """A C struct of options (``c_name``), filled by name from Python (the extension's one filler per struct)."""

    c_name: str
    doc: str
    fields: tuple[Field, ...]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.fields)


#: How a run is limited and measured: the simulator's and the camera loop's.
LIMITS = Options("nav_run_limits", "how a run is limited and measured (the simulator's and the camera loop's)", (
    Field("tol", "double", "pose (and speed) tolerance of converged, lengths in units of scale"),
    Field("t_max", "double", "time limit, s (inf: none)"),
    Field("max_steps", "long", "step limit: integrator steps, or frames"),
    Field("rtol", "double", "the continuous integrator's relative local error tolerance"),
    Field("atol", "double", "its absolute tolerance, lengths in units of scale"),
    Field("h0", "double", "its largest first step, s"),
    Field("scale", "double", "the (true) body's length scale L (the edge's feature span): lengths are in it"),
))
#: The unicycle's members of the simulator's and the servo's options (options.plant_members fills them).
UNICYCLE_FIELDS = (
    Field("camera", "view", "the unicycle's camera: on the base (onboard) or fixed"),
    Field("mount_theta", "double", "the unicycle's mount (theta, x, y): the camera frame in the base frame "
          "(onboard), or the body's frame in the base frame (fixed)"),
    Field("mount_x", "double", "its x"),
    Field("mount_y", "double", "its y"),
)
#: How the simulator runs the navigation-function law.
SIM_OPTIONS = Options("nav_sim_options", "how the simulator runs the navigation-function law (Options)", (
    Field("plant", "plant", "the plant: velocity (first order), torque (second order), or a unicycle's (v, omega)"),
    *UNICYCLE_FIELDS,
    Field("unicycle_law", "unicycle_law", "the kinematic unicycle's law: the hybrid (down and across) or down alone"),
    Field("flow", "flow", "the continuous clock: -grad phi / (1 - phi) (barrier) or -grad phi (exact)"),
    Field("metric", "metric", "the metric M of u = -gain M grad phi"),
    Field("inertia", "double", "the image metric's inertia m near the goal (G = L^T L + m S)"),
    Field("gain", "double", "the law's gain"),
    Field("damping", "double", "K_d of the second-order law"),
    Field("vmax", "double", "the first-order |u| limit (0: none)"),
    Field("hold", "double", "the zero-order hold's period, s (0: continuous control)"),
    Field("substeps", "long", "visibility checks of a held command per period, 1..NAV_MAX_SUBSTEPS"),
    Field("safe_hold", "bool", "shorten each held command until the period stays in V, the certificate not up"),
))
#: The image servo's options (what nav_servo_setup takes; nav_servo_init fills them from nav_servo_params).
SERVO_OPTIONS = Options("nav_servo_options", "the image servo's law, estimator and clock", (
    Field("law", "law", "the law (LAWS)"),
    Field("estimator", "estimator", "how the pose is estimated from frames (ESTIMATORS)"),
    Field("plant", "plant", "what the command is: a velocity (first order), a torque (second order) or a "
          "unicycle's (v, omega)"),
    *UNICYCLE_FIELDS,
    Field("metric", "metric", "the navigation-function law's metric"),
    Field("inertia", "double", "the image metric's inertia m near the goal"),
    Field("gain", "double", "the law's gain"),
    Field("damping", "double", "K_d of the second-order law"),
    Field("umax", "double", "the |u| limit (0: none)"),
    Field("hold", "double", "the period between frames, s: the command is held this long"),
    Field("delay", "long", "known latency, whole frames, 0..NAV_SERVO_MAX_DELAY"),
    Field("noise", "double", "the image noise sigma the filter assumes (image units)"),
    Field("substeps", "long", "visibility checks of a held command per period, 1..NAV_MAX_SUBSTEPS"),
    Field("metric_scale", "double", "the model body's length scale: l of the image metric's S = diag(1, 1/l^2, 1/l^2)"),
))
#: The camera loop's own options, for sampled runs (seconds; 0: off).
LOOP_OPTIONS = Options("nav_loop_options", "when a sampled camera-loop run has settled or is stopped, and the true "
                       "unicycle", (
    Field("settle", "double", "how long a run must stay within tol to have converged, s (0: the first frame within)"),
    Field("stop_after", "double", "\"stopped\": at rest waiting for frames longer than this, s (0: never)"),
    Field("progress_window", "double", "\"no progress\": the least pose error did not fall fast enough over "
          "windows this long, s (0: never)"),
    Field("true_mount_theta", "double", "the true unicycle's mount (theta, x, y) (the servo's options hold the "
          "model's)"),
    Field("true_mount_x", "double", "its x"),
    Field("true_mount_y", "double", "its y"),
    Field("speed_gain", "double", "the true unicycle's (v, omega) over the commanded: its wheels' radius over "
          "the model's (1: exact)"),
))
#: The SE(3) camera loop's options (compare-se3's rows and columns).
SE3_LOOP_OPTIONS = Options("nav_se3_loop_options", "the SE(3) camera loop: the law, its estimator, the camera's "
                           "clock and noise", (
    Field("law", "se3_law", "the law (SE3_LAWS)"),
    Field("estimator", "estimator", "the pose each frame shows (frame), or the pose filter's over the frames (ekf)"),
    Field("hold", "double", "the period between frames, s: the twist is held this long (0: continuous control on "
          "the exact image)"),
    Field("delay", "long", "frames late, 0..NAV_SERVO_MAX_DELAY: the pose read is brought to the present along the "
          "twists held since"),
    Field("noise", "double", "the image noise sigma: f sigma on s and m, sigma on beta and the tangent's angle"),
    Field("filter_noise", "double", "the noise sigma the pose filter assumes (> 0)"),
    Field("motion_error", "double", "the pose filter's share of a held twist's motion that is its error (> 0)"),
    Field("memory", "double", "the pose filter's fading memory, in frames (> 0)"),
    Field("substeps", "long", "visibility checks of a held twist per period, 1..NAV_MAX_SUBSTEPS"),
    Field("settle", "double", "how long a sampled run must stay within tol to have converged, s"),
    Field("vmax", "double", "the body's largest speed |v|, m/s (0: none): a faster twist is scaled down whole"),
    Field("wmax", "double", "its largest turning rate |w|, rad/s (0: none)"),
))
#: Every options struct, by its C name.
OPTIONS = {o.c_name: o for o in (LIMITS, SIM_OPTIONS, SERVO_OPTIONS, LOOP_OPTIONS, SE3_LOOP_OPTIONS)}
#: The simulator's result vector, by position.
SIM_RESULTS = ("reason", "t", "error", "steps", "rejected", "evals", "phi", "one_minus_phi",
               "min_one_minus_phi", "x0", "x1", "x2", "x3", "x4", "x5")
#: The camera loop's result vector, by position.
COMPARE_RESULTS = ("reason", "t", "error", "path_length", "steps", "evals", "x0", "x1", "x2", "x3", "x4", "x5",
                   "reversals")


#: The SE(3) pose filter's defaults (se3.PoseFilter, the C nav_se3_filter of the SE(3) servo): the held twist is
#: executed to within this share of itself (a model's error), and the covariance is inflated each period so that
#: the estimate weighs about this many recent frames (a fading memory: it keeps listening at rest, where the held
#: twist, and so the motion's error, vanish).
SE3_MOTION_ERROR, SE3_MEMORY = 0.1, 10.0
#: phi is a navigation function for exponents k > K_MIN = 7/2 (C: NAV_K_MIN; _checks.exponent checks it for
#: EdgeController and the config file, nav_servo_init for the C servo).
K_MIN = 3.5


def law_plants(plant: str) -> int:
    """The laws that drive ``plant``, as bits by LAWS' position (C: NAV_LAWS_<PLANT>)."""
    return sum(1 << i for i, law in enumerate(LAWS) if plant in law.plants)


def constants() -> dict[str, float]:
    """Every number rendered into C as ``NAV_<name>``."""
    k_rho, k_alpha, k_beta = POLAR_GAINS
    return {"K_MIN": K_MIN, "POLAR_K_RHO": k_rho, "POLAR_K_ALPHA": k_alpha, "POLAR_K_BETA": k_beta,
            "SE3_MOTION_ERROR": SE3_MOTION_ERROR, "SE3_MEMORY": SE3_MEMORY,
            **{f"LAWS_{c_name(plant).upper()}": law_plants(plant) for plant in PLANTS}}


def c_name(name: str) -> str:
    """The C identifier part of a registry name: ``"ibvs-current"`` -> ``ibvs_current``."""
    return name.replace("-", "_").replace(" ", "_")


def enumerations() -> dict[str, tuple[str, ...]]:
    """Every list rendered into C, by the prefix of its constants (the extension's ``ENUMS``)."""
    return {"END": END_REASONS, "SERVO": SERVO_STATUSES, "PLANT": PLANTS, "VIEW": VIEWS,
            "UNICYCLE_LAW": UNICYCLE_LAWS, "MODE": UNICYCLE_MODES, "FLOW": FLOWS, "METRIC": METRICS,
            "LAW": tuple(law.name for law in LAWS), "ESTIMATOR": ESTIMATORS, "SE3_LAW": SE3_LAWS,
            "SIM_RES": SIM_RESULTS, "CMP_RES": COMPARE_RESULTS}


#: The lists whose entries are implemented by a hand-written C function each (X-macro lists).
IMPLEMENTED = ("PLANT", "LAW", "ESTIMATOR")
