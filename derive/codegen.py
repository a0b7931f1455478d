"""Generate generated/: CasADi's C for every navservo function, a batch kernel of each (emitted
from CasADi's instruction list by navservo.derive.batch), the tables and enumerations the
hand-written C of runtime/c/ reads, and a manifest.

``generate(dir)`` rewrites the folder; ``check(dir)`` regenerates into a temporary folder
and names the files that differ (the compare-or-update pattern).  The manifest records
the generator versions and a hash of the derivation's inputs, so a stale or
differently-generated folder is recognised.
"""

from __future__ import annotations

import functools
import hashlib
import json
import tempfile
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import casadi as ca
import jinja2
import sympy as sp

from navservo import registry

from . import batch
from . import model as M
from . import se3 as S
from .to_casadi import sympy_to_casadi

BASENAME = "navservo_generated"
MODULE = "navservo_module.c"
BATCH = "navservo_batch"
ENUMS = "navservo_enums.h"
MANIFEST = "manifest.json"
GENERATORS = ("sympy", "casadi", "jinja2")
HERE = Path(__file__).resolve().parent
#: The integer k with specialised functions (no log, exp or pow): 4, the paper's example, and 6,
#: navservo's default.
INTEGER_K = (4, 6)
#: The sources the generated code is a function of (hashed into the manifest).
INPUTS = (HERE / "model.py", HERE / "se3.py", HERE / "to_casadi.py", HERE / "codegen.py", HERE / "batch.py",
          HERE / "templates/module.c.j2",
          HERE / "templates/enums.h.j2", Path(registry.__file__).resolve())


@dataclass(frozen=True)
class Spec:
    """One generated function: named inputs (first one batched) and outputs, and its meaning."""

    name: str
    inputs: list[tuple[str, list[sp.Symbol]]]
    outputs: list[tuple[str, list[sp.Expr]]]
    doc: str
    valid: sp.Basic = sp.true  # where the outputs mean something; NaN elsewhere
    steps: tuple = ()
    hessian: bool = False       # also output d(grad)/dq by CasADi's AD of the converted graph


def _in_image(z, ze):
    return sp.And(*[sp.StrictLessThan(-ze, zi) for zi in z], *[sp.StrictLessThan(zi, ze) for zi in z])


def visible_condition(m: M.Model) -> sp.Basic:
    """Eq. 8: the edge faces the camera and every feature is in front of it and inside the wedge."""
    return sp.And(sp.StrictGreaterThan(m.v, 0), *[sp.StrictGreaterThan(d, 0) for d in m.depth],
                  _in_image(m.z, m.ze))


def specs() -> list[Spec]:
    """Every function the runtime needs, built from the SymPy model."""
    geometry = ("geometry", list(M.PREPARED))
    base = M.build("rational")
    visible = visible_condition(base)
    out = [
        Spec("navservo_prepare", [("geometry", list(M.GEOMETRY))], [("prepared", M.prepared_values())],
             "the prepared geometry every other function takes: geometry-only terms computed once"),
        Spec("navservo_sense", [("q", list(M.Q)), geometry],
             [("z", base.z), ("v", [base.v]), ("depth", base.depth),
              ("visible", [sp.Piecewise((1, visible), (0, True))])],
             "image z = c(psi(q)), facing v, feature depths and visibility (1 or 0), unmasked"),
        Spec("navservo_interaction", [("q", list(M.Q)), geometry],
             [("z", base.z), ("L", list(sp.Matrix(base.z).jacobian(M.Q)))],
             "image z and the interaction matrix L = dz/dq (row-major 3x3) of classical IBVS; NaN outside V",
             valid=visible),
        Spec("navservo_pose_from_image", [("z", list(M.Z)), geometry],
             [("q", M.pose_from_image())],
             "closed-form c^-1: the configuration q whose edge has image z; NaN outside I",
             valid=sp.And(_in_image(M.Z, base.ze), *[sp.StrictLessThan(M.Z[i], M.Z[i + 1]) for i in range(2)])),
        Spec("navservo_mirror_pose", [("q", list(M.Q)), geometry], [("mirror", M.mirror_pose())],
             "the configuration whose edge is q's reflected in the ray through its middle feature (v changes "
             "sign): where c^-1 rounds to it, the start of Newton's method inside V"),
        Spec("navservo_flip_pose", [("q", list(M.Q)), geometry], [("flip", M.flip_pose())],
             "the configuration whose edge is q's reflected in the line across the ray through its middle feature "
             "(the tilt to the line of sight changes sign, the facing stays): an affine camera's ambiguity, the "
             "pose filter's second hypothesis"),
    ]
    for camera in registry.VIEWS:
        out.append(Spec(f"navservo_unicycle_{camera}", [("q", list(M.Q)), geometry, ("mount", list(M.MOUNT))],
                        [("B", list(M.unicycle_field(camera)))],
                        f"the unicycle's admissible field B(q) (row-major 3x2): q' = B(q) (v, omega), the camera "
                        f"{'on the base at mount' if camera == 'onboard' else 'fixed, the body on the base at mount'}"))
        out.append(Spec(f"navservo_unicycle_hold_{camera}",
                        [("q", list(M.Q)), geometry, ("held", [*M.MOUNT, M.V, M.OMEGA, M.TAU])],
                        [("q_next", M.unicycle_hold(camera))],
                        f"the pose after (v, omega) held tau seconds (an exact arc), camera {camera}, at mount"))
        out.append(Spec(f"navservo_unicycle_base_{camera}", [("q", list(M.Q)), geometry, ("mount", list(M.MOUNT))],
                        [("base", M.base_pose_of(camera))],
                        f"the base's pose (theta, x, y) in the world: the body's frame (the landmark) for camera "
                        f"onboard, the camera's for fixed; camera {camera}, at mount"))
        posture = M.unicycle_posture(camera)
        out.append(Spec(f"navservo_unicycle_posture_{camera}",
                        [("q", list(M.Q)), geometry, ("mount_goal", [*M.MOUNT, *M.QSTAR])],
                        [("posture", posture), ("jacobian", list(sp.Matrix(posture).jacobian(M.Q)))],
                        f"the base's pose relative to its pose at the goal q* (heading, lateral, forward) and its "
                        f"Jacobian d/dq (row-major 3x3), camera {camera}, at mount"))
    for name, bl in M.BLOWUPS.items():
        m = base if name == "rational" else M.build(bl)
        special = {k: M.build(bl, integer_k=k) for k in INTEGER_K}
        out.append(Spec(f"navservo_blowup_{name}", [("z", list(M.Z)), geometry],
                        [("y", [bl.beta(zi, base.ze) for zi in M.Z]),
                         ("slope", [bl.slope(zi, base.ze) for zi in M.Z])],
                        f"blow-up y = b(z) and its slope beta'(z), beta = {bl.description}; NaN outside (-zE, zE)",
                        valid=_in_image(M.Z, base.ze)))
        state = [("q", list(M.Q)), geometry, ("goal", list(M.GOAL))]
        for k, mk in ((0, m), *special.items()):
            out.append(Spec(f"navservo_eval{k or ''}_{name}", state,
                            [("phi", [mk.phi]), ("one_minus_phi", [mk.one_minus_phi]), ("grad", mk.grad)],
                            f"as navservo_eval_{name}, specialised for k = {k} (no log, exp or pow; the goal's k "
                            f"unused)" if k else
                            f"phi, 1 - phi and grad phi (stable forms), beta = {bl.description}; NaN outside V",
                            valid=visible, steps=tuple(mk.steps)))
        for k, mk in ((0, m), *special.items()):
            out.append(Spec(f"navservo_evalh{k or ''}_{name}", state,
                            [("phi", [mk.phi]), ("one_minus_phi", [mk.one_minus_phi]), ("grad", mk.grad)],
                            f"as navservo_evalh_{name}, specialised for k = {k} (the goal's k unused)" if k else
                            f"phi, 1 - phi, grad phi and its Hessian (row-major), beta = {bl.description}; NaN "
                            "outside V",
                            valid=visible, steps=tuple(mk.steps), hessian=True))
        for k, mk in ((0, m), *special.items()):
            out.append(Spec(
                f"navservo_image{k or ''}_{name}", [("x", [*M.Q, *M.QDOT]), geometry, ("goal", list(M.GOAL))],
                [("phi", [mk.phi]), ("one_minus_phi", [mk.one_minus_phi]), ("grad_z", mk.grad_z),
                 ("L", mk.jac_z), ("curv", mk.curv)],
                f"phi, 1 - phi, the gradient of phi in the image z, L = dz/dq (row-major: the interaction matrix) and "
                f"qdot^T (d^2 z / dq^2) qdot at x = (q, qdot){f', for k = {k}' if k else ''}, "
                f"beta = {bl.description}; NaN outside V", valid=visible, steps=tuple(mk.steps)))
    out += se3_specs()
    return out


def se3_specs() -> list[Spec]:
    """The six-degree-of-freedom problem's functions (derive/se3.py): a pinhole camera, a sphere target."""
    target = ("target", list(S.GEOMETRY))
    pose = ("pose", list(S.POSE))
    in_view = S.visible()
    steps, phi, omp, grad, u = S.law()
    steps2, phi2, energy, tau = S.second_order_law()
    read_steps, read_pose, read_sensitivity = S.pose_from_image()
    return [
        Spec("navservo_se3_image", [pose, target],
             [("zeta", S.image()), ("visible", [sp.Piecewise((1, in_view), (0, True))])],
             "what the camera shows of the sphere target at pose H = (R row-major, p): zeta = (s, beta, m, tau), "
             "the image of the centre's direction, the angular radius, the marked point's image and the tangent's "
             "unit image direction; visibility (1 or 0), unmasked"),
        Spec("navservo_se3_model", [pose, target],
             [("mu", S.model()), ("J", list(S.model_jacobian()))],
             "the model coordinates mu = (a, h, b, c) in D x (0, 1) x D x S^1 of the pose and J = d mu / d(v, w) "
             "(row-major 7x6) for the target's twist in the camera frame (p' = v, R' = [w]x R); NaN outside V",
             valid=in_view),
        Spec("navservo_se3_model_from_image", [("zeta", list(S.ZETA)), target], [("mu", S.model_from_image())],
             "the model coordinates mu from the image zeta alone; NaN where zeta is not the image of a pose in V",
             valid=S.image_valid()),
        Spec("navservo_se3_pose_from_image", [("zeta", list(S.ZETA)), target],
             [("pose", read_pose), ("D", list(read_sensitivity))],
             "the pose (R row-major, p) the image zeta shows and D, its twist (v, w) per unit of zeta (row-major "
             "6x7): a filter's measurement covariance is D Sigma_zeta D^T; NaN where zeta is not the image of a pose "
             "in V", valid=S.image_valid(), steps=tuple(read_steps)),
        Spec("navservo_se3_pose_from_model", [("mu", list(S.MU)), target], [("pose", S.pose_from_model())],
             "the inverse of the model coordinates: the pose (R row-major, p) with coordinates mu (c taken as a "
             "direction); NaN outside the model space", valid=S.model_valid()),
        Spec("navservo_se3_interaction", [pose, target],
             [("features", S.features()), ("L", list(S.interaction()))],
             "classical IBVS's six image features of the sphere target (s, beta, m, the tangent's image angle psi) and "
             "their interaction matrix L = d features / d(v, w) (row-major 6x6); NaN outside V", valid=in_view),
        Spec("navservo_se3_law", [pose, target, ("goal", list(S.GOAL))],
             [("phi", [phi]), ("one_minus_phi", [omp]), ("grad", grad), ("u", u)],
             "phi = V / (1 + V) on the model space pulled back to the pose, 1 - phi, its gradient in the twist "
             "(J^T grad_mu phi) and the first-order law's twist u = K(mu) mu', mu' = -gain P grad_mu phi / (1 - phi) "
             "(goal: mu* and the gain); NaN outside V", valid=in_view, steps=tuple(steps)),
        Spec("navservo_se3_second_order", [("state", [*S.POSE, *S.TWIST]), target, ("goal", list(S.GOAL2))],
             [("phi", [phi2]), ("energy", [energy]), ("tau", tau)],
             "the second-order law at the state (pose H: R row-major, p; its twist (v, w)) of the plant "
             "(v, w)' = tau: phi, the energy "
             "|mu'|^2 / 2 + gain log(1 + V) (mu' = J (v, w)) and tau = (p'', w') under which "
             "mu'' = P (-gain grad_mu log(1 + V) - damping mu'), so that the energy's rate is -damping |mu'|^2 "
             "(goal: mu*, the gain and the damping); NaN outside V", valid=in_view, steps=tuple(steps2)),
    ]


def to_casadi_function(spec: Spec) -> ca.Function:
    """The CasADi Function of a spec, NaN wherever its validity condition fails."""
    sx_in = [ca.SX.sym(name, len(syms)) for name, syms in spec.inputs]
    inputs = {s: sx[i] for (_, syms), sx in zip(spec.inputs, sx_in, strict=True) for i, s in enumerate(syms)}
    flat = [e for _, exprs in spec.outputs for e in exprs]
    # one mask, 0 inside the valid set and NaN outside, added to every output (x + 0 = x)
    mask = sp.Piecewise((0, spec.valid), (sp.nan, True))
    masked = flat if spec.valid is sp.true else [e + mask for e in flat]
    steps = [(sym, rhs) for sym, rhs in spec.steps]
    if spec.name != "navservo_prepare":
        masked, steps = [M.hoist(e) for e in masked], [(sym, M.hoist(rhs)) for sym, rhs in steps]
    sx = sympy_to_casadi(masked, inputs, steps)
    sx_out, at = [], 0
    for _, exprs in spec.outputs:
        sx_out.append(ca.vertcat(*sx[at:at + len(exprs)]))
        at += len(exprs)
    names = [n for n, _ in spec.outputs]
    if spec.hessian:
        sx_out.append(ca.reshape(ca.jacobian(sx_out[names.index("grad")], sx_in[0]).T, -1, 1))
        names.append("hess")
    return ca.Function(spec.name, sx_in, sx_out, [n for n, _ in spec.inputs], names)


def _signature(spec: Spec, f: ca.Function) -> dict:
    return {
        "name": spec.name, "doc": spec.doc,
        "inputs": [{"name": n, "size": len(s), "fields": [str(x) for x in s]} for n, s in spec.inputs],
        "outputs": [{"name": f.name_out(i), "size": f.numel_out(i)} for i in range(f.n_out())],
        "sz_arg": f.sz_arg(), "sz_res": f.sz_res(), "sz_iw": f.sz_iw(), "sz_w": f.sz_w(),
        "instructions": f.n_instructions(),
    }


def _c_string(text: str) -> str:
    """A C string literal of ASCII text."""
    if not text.isascii():
        raise ValueError(f"not ASCII: {text!r}")
    return json.dumps(text)


def _navigation_functions(functions: list[dict]) -> list[dict]:
    """The navigation functions the loops run: every blow-up's general and specialised-k function,
    each with its Hessian function (of the same k) for the stiff integrator and its image-space
    function for the metric laws."""
    sizes = {f["name"]: f for f in functions}
    out = []
    for blowup in M.BLOWUPS:
        for name, k in ((f"navservo_eval_{blowup}", 0), *((f"navservo_eval{k}_{blowup}", k) for k in INTEGER_K)):
            ins = sizes[name]["inputs"]
            out.append({"name": name, "blowup": blowup, "k": k, "hessian": name.replace("_eval", "_evalh"),
                        "image": name.replace("_eval", "_image"),
                        "n_geometry": ins[1]["size"], "n_goal": ins[2]["size"]})
    return out


def inputs_hash() -> str:
    """sha256 over the derivation's sources and templates: what the generated code is a function of."""
    h = hashlib.sha256()
    for path in INPUTS:
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def generator_versions() -> dict[str, str]:
    return {name: metadata.version(name) for name in GENERATORS}


_C_TYPES = {"double": "double", "long": "long", "bool": "bool"}


def _kind(type_: str) -> str:
    """How the extension reads an option member of this registry type: DOUBLE, LONG, BOOL or ENUM."""
    return type_.upper() if type_ in _C_TYPES else "ENUM"


def _c_type(type_: str) -> str:
    """The C type of an option member of this registry type (an enumeration's typedef)."""
    if type_ in _C_TYPES:
        return _C_TYPES[type_]
    if type_.upper() not in registry.enumerations():
        raise ValueError(f"registry: no enumeration {type_!r} for an option member")
    return f"nav_{type_}_kind"


def generate(out_dir: Path) -> list[Path]:
    """Derive, generate C with CasADi, render the glue, write the manifest; returns the files."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    pairs = [(s, to_casadi_function(s)) for s in specs()]
    cg = ca.CodeGenerator(BASENAME + ".c", {"with_header": True})
    for _, f in pairs:
        cg.add(f)
    cg.generate(str(out_dir) + "/")
    batch_h, batch_c = batch.emit([f for _, f in pairs])
    (out_dir / (BATCH + ".h")).write_text(batch_h)
    (out_dir / (BATCH + ".c")).write_text(batch_c)
    functions = [_signature(s, f) for s, f in pairs]
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(HERE / "templates"),
                             trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True,
                             undefined=jinja2.StrictUndefined)
    env.filters["cstr"] = _c_string
    env.filters["repr"] = repr
    signatures = {f["name"]: {"inputs": f["inputs"], "outputs": f["outputs"]} for f in functions}
    (out_dir / MODULE).write_text(env.get_template("module.c.j2").render(
        header=BASENAME + ".h", functions=functions, navfns=_navigation_functions(functions),
        signatures_json=json.dumps(signatures, separators=(",", ":"))))
    enums = registry.enumerations()
    (out_dir / ENUMS).write_text(env.get_template("enums.h.j2").render(
        enums=enums, implemented=registry.IMPLEMENTED, c_name=registry.c_name, constants=registry.constants(),
        options=registry.OPTIONS.values(), c_type=_c_type, kind=_kind,
        enums_json=json.dumps(enums, separators=(",", ":")),
        max_sz_w=max(f["sz_w"] for f in functions), max_sz_iw=max(f["sz_iw"] for f in functions),
        max_sz_arg=max(f["sz_arg"] for f in functions), max_sz_res=max(f["sz_res"] for f in functions),
        prepared_tan_alpha=M.PREPARED.index(M.TANA), n_prepared=len(M.PREPARED),
        max_input=max(i["size"] for f in functions for i in f["inputs"][1:])))
    files = [out_dir / (BASENAME + ".c"), out_dir / (BASENAME + ".h"), out_dir / (BATCH + ".c"),
             out_dir / (BATCH + ".h"), out_dir / MODULE, out_dir / ENUMS]
    manifest = {
        "generators": generator_versions(),
        "inputs_sha256": inputs_hash(),
        "files": {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in files},
        "functions": functions,
    }
    (out_dir / MANIFEST).write_text(json.dumps(manifest, indent=2) + "\n")
    return files + [out_dir / MANIFEST]


def check(out_dir: Path) -> list[str]:
    """Problems that make the checked-in folder differ from a fresh derivation (empty: up to date)."""
    out_dir = Path(out_dir)
    problems = []
    try:
        recorded = json.loads((out_dir / MANIFEST).read_text())["generators"]
    except (OSError, ValueError, KeyError):
        recorded = {}
    mismatched = {k: (recorded.get(k), v) for k, v in generator_versions().items() if recorded.get(k) != v}
    for name, (want, have) in mismatched.items():
        problems.append(f"generator version: {name} {have} is installed, {MANIFEST} pins {want} "
                        f"(pip install -e '.[derive]')")
    for name, data in _derived(inputs_hash(), json.dumps(generator_versions())).items():
        old = out_dir / name
        if not old.exists():
            problems.append(f"{old}: missing")
        elif old.read_bytes() != data:
            problems.append(f"{old}: differs from what the derivation produces now")
    return problems


@functools.lru_cache(maxsize=2)
def _derived(inputs: str, generators: str) -> dict[str, bytes]:
    """What ``generate`` writes, by file name, for these derivation sources and generator versions (a process
    derives once: the derivation is deterministic)."""
    with tempfile.TemporaryDirectory() as tmp:
        return {p.name: p.read_bytes() for p in generate(Path(tmp))}
