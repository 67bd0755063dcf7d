"""Read an OpenSim model (``.osim`` XML) into an :class:`EyeModel`, with the standard library only.

Both format generations are read: OpenSim 3.x (document version < 30500: joints inside
their child bodies, ``<body>`` names on path points) and 4.x (a ``JointSet``, socket
paths, ``PhysicalOffsetFrame`` s). What is read:

* the eye: the body that carries the six muscles' insertions, and its joint, a
  ``CustomJoint`` with three rotational coordinates whose axes, applied in order, are
  the Fick axes yaw (superior), pitch (temporal) and roll (anterior); any other order is
  refused. Coordinates 0 are primary position.
* each muscle (any path actuator whose name says which of LR, MR, SR, IR, SO, IO it is,
  e.g. ``r_Lateral_Rectus``): its ``PathPoint`` s — origin, via points and pulley on
  ground, the insertion (last or first point) on the eye; its wrap object, a
  ``WrapSphere`` or a ``WrapEllipsoid`` with equal axes on the eye (a non-spherical
  ellipsoid is refused); ``max_isometric_force`` (F0, N), ``optimal_fiber_length``,
  ``tendon_slack_length`` and ``pennation_angle_at_optimal``.
* the eye's mass and inertia (isotropic, centre of mass at the joint centre), and the
  passive orbital tissue: a ``SpringGeneralizedForce`` per eye coordinate (stiffness,
  viscosity) or an ``ExpressionBasedCoordinateForce`` whose expression is a polynomial
  in q and qdot (its linear terms k_p, k_v and its cubic term k_c, the ``orbital`` and
  ``hold`` loads' −k_c |θ|² θ, :mod:`eomopt.mechanics.orbit`; other terms are ignored
  with a logged line). Per coordinate OpenSim's cubic term is −k_c q³; eomopt's isotropic
  −k_c |θ|² θ equals it for a rotation about one coordinate axis.

Frame and units. OpenSim models are in metres, newtons and kilograms, with the ground
frame x anterior, y superior, z to the subject's right. eomopt's frame (right eye) is x
temporal, y anterior, z superior, origin at the globe centre, so for a right eye

    (x, y, z)_eomopt = (z, x, y)_OpenSim − eye joint centre,

a proper rotation. A left eye is mirrored into the right-eye frame,
(x, y, z)_eomopt = (−z, x, y)_OpenSim, so that its temporal side is +x; its joint axes
map as pseudovectors (a mirrored rotation turns the other way), and the model is
flagged ``mirrored``. The mapping is checked against anatomy (LR inserts temporally,
MR nasally, SR above, IR below); a file that does not fit is refused.

Everything eomopt does not model — controllers, constraints, markers, meshes, probes,
other forces and bodies — is ignored with one logged line each (logger
``eomopt.model.osim``, level INFO). Every malformed file raises a :class:`ProblemError`
naming the file, the element and what was expected.

With the imported model, ``strength_mode = "capacity"`` (G holds the physical moment
arms, F0 is the file's) and ``wrap_mode = "sphere"`` (OpenSim's WrapSphere path); the
``activation`` formulation is then OpenSim's static optimisation with ideal force
generators (minimise Σ (F_i / F0_i)² subject to G F = T, F ≥ 0).
"""

from __future__ import annotations

import hashlib
import logging
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from eomopt.errors import ProblemError
from eomopt.model.bundled import bundled_name
from eomopt.model.eye import F0_PER_STRENGTH_N, EyeModel, Muscle
from eomopt.model.muscles import MUSCLES

logger = logging.getLogger(__name__)

#: OpenSim ground (x anterior, y superior, z right) → eomopt right eye (x temporal, y anterior, z superior).
RIGHT_EYE_FRAME = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
#: OpenSim ground → eomopt's right-eye frame for a left eye: temporal is −z in OpenSim.
LEFT_EYE_FRAME = np.diag([-1.0, 1.0, 1.0]) @ RIGHT_EYE_FRAME
#: The Fick axes in eomopt's frame, in the order the joint must apply them.
FICK_AXES = (("yaw", np.array([0.0, 0.0, 1.0]), "superior"), ("pitch", np.array([1.0, 0.0, 0.0]), "temporal"),
             ("roll", np.array([0.0, 1.0, 0.0]), "anterior"))
_OSIM_AXIS_NAMES = {"superior": "y", "temporal": "±z", "anterior": "x"}
#: Relative tolerance for equal ellipsoid axes, isotropic inertia and unit joint axes.
_RTOL = 1e-9


@dataclass(frozen=True)
class OsimImport:
    """An OpenSim model read into eomopt, with what was mapped and what was ignored.

    Attributes:
        model: the eye model (SI units, eomopt's right-eye frame).
        file: the .osim file.
        model_name: the ``<Model name=...>`` of the file.
        document_version: the ``OpenSimDocument Version`` (e.g. 30000, 30516, 40000).
        eye: ``"right"`` or ``"left"`` (a left eye is mirrored: ``model.mirrored``).
        eye_body: name of the eye body.
        joint: name of the eye joint.
        muscle_names: file name of each muscle, by eomopt name (LR, ..., IO).
        coordinates: (file coordinate name, sign) for yaw, pitch and roll: Fick angle =
            sign × coordinate.
        frame: 3×3 matrix taking OpenSim ground vectors to eomopt's frame.
        centre: the eye joint centre in OpenSim ground (m).
        wraps: a description of each muscle's wrap object, by eomopt name.
        ignored: one line per element eomopt does not model.
    """

    model: EyeModel
    file: str
    model_name: str
    document_version: int
    eye: str
    eye_body: str
    joint: str
    muscle_names: dict
    coordinates: tuple
    frame: np.ndarray
    centre: np.ndarray
    wraps: dict
    ignored: tuple

    @property
    def coordinate_signs(self) -> np.ndarray:
        """Sign s of each coordinate, shape (3,): Fick (yaw, pitch, roll) = s × q."""
        return np.array([s for _, s in self.coordinates], dtype=float)


class _Ctx:
    """Error context: the file, and helpers that raise ProblemError naming an element."""

    def __init__(self, file: str):
        self.file = file

    def error(self, message: str, element: str | None = None, muscle: str | None = None):
        return ProblemError(message, file=self.file, muscle=muscle, field=element)


# --- small XML helpers ----------------------------------------------------------------
def _text(el: ET.Element | None) -> str | None:
    return None if el is None or el.text is None else el.text.strip()


def _child(el: ET.Element, *path: str) -> ET.Element | None:
    """First descendant along ``path`` (tag names), or None."""
    for tag in path:
        if el is None:
            return None
        el = el.find(tag)
    return el


def _objects(el: ET.Element | None) -> list[ET.Element]:
    """Children of a Set's ``<objects>`` (or of ``el`` itself when it has no ``<objects>``)."""
    if el is None:
        return []
    objs = el.find("objects")
    return list(objs) if objs is not None else list(el)


def _floats(ctx: _Ctx, el: ET.Element | None, where: str, n: int | None = None, *, muscle=None,
            default=None) -> np.ndarray | None:
    """Whitespace-separated finite floats of an element (None or ``default`` when absent)."""
    text = _text(el)
    if text is None or text == "":
        if default is not None:
            return np.asarray(default, dtype=float)
        raise ctx.error(f"expected {n or 'some'} number{'s' if n != 1 else ''}, found none", where, muscle)
    try:
        values = np.array([float(v) for v in text.split()])
    except ValueError:
        raise ctx.error(f"expected numbers, got {text!r}", where, muscle) from None
    if n is not None and values.size != n:
        raise ctx.error(f"expected {n} numbers, got {values.size} ({text!r})", where, muscle)
    if not np.all(np.isfinite(values)):
        raise ctx.error(f"expected finite numbers, got {text!r}", where, muscle)
    return values


def _float(ctx, el, where, *, muscle=None, default=None) -> float | None:
    if el is None or not _text(el):
        return default
    return float(_floats(ctx, el, where, 1, muscle=muscle)[0])


def _socket(el: ET.Element, name: str) -> str | None:
    """The last path component of a 4.x socket (``socket_NAME_connectee_name`` or ``socket_NAME``)."""
    for tag in (f"socket_{name}_connectee_name", f"socket_{name}"):
        text = _text(el.find(tag))
        if text:
            return text.rstrip("/").split("/")[-1]
    return None


def _xyz_rotation(angles) -> np.ndarray:
    """OpenSim's body-fixed X-Y-Z Euler angles (rad) as a rotation matrix."""
    return Rotation.from_euler("XYZ", np.asarray(angles, dtype=float)).as_matrix()


# --- names ------------------------------------------------------------------------------
_TOKEN = re.compile(r"[A-Z]?[a-z]+|[A-Z]+(?![a-z])|\d+")
_WORDS = {
    "lateral": "L", "lateralis": "L", "lat": "L", "medial": "M", "medialis": "M", "med": "M",
    "superior": "S", "sup": "S", "inferior": "I", "inf": "I",
    "rectus": "R", "rect": "R", "oblique": "O", "obliquus": "O", "obl": "O",
}
_SIDES = {"r": "right", "right": "right", "l": "left", "left": "left"}


def muscle_identity(name: str) -> tuple[str | None, str | None]:
    """(eomopt muscle name or None, side ``"right"`` / ``"left"`` or None) from a file's muscle name.

    Recognises full names in English or Latin (``r_Lateral_Rectus``, ``rectus_lateralis_l``,
    ``obliquus superior``) and abbreviations as tokens (``LR``, ``r_SO``, ``RLR``).
    """
    tokens = [t.lower() for t in _TOKEN.findall(name.replace("_", " ").replace("-", " "))]
    side = next((_SIDES[t] for t in tokens if t in _SIDES), None)
    letters = {_WORDS[t] for t in tokens if t in _WORDS}
    kind = "R" if "R" in letters else "O" if "O" in letters else None
    where = [c for c in "LMSI" if c in letters]
    if kind and len(where) == 1:
        code = where[0] + kind
        if code in MUSCLES:
            return code, side
    for t in tokens:
        abbrev = t.upper()
        if abbrev in MUSCLES:
            return abbrev, side
        if len(t) == 3 and t[0] in "rl" and t[1:].upper() in MUSCLES:
            return t[1:].upper(), side or _SIDES[t[0]]
    return None, side


def _body_side(name: str) -> str | None:
    tokens = [t.lower() for t in _TOKEN.findall(name.replace("_", " ").replace("-", " "))]
    return next((_SIDES[t] for t in tokens if t in _SIDES), None)


# --- frames -----------------------------------------------------------------------------
@dataclass(frozen=True)
class _Frame:
    """A frame fixed to a body: its pose in the body, x_body = R x_frame + t."""

    body: str
    R: np.ndarray
    t: np.ndarray

    def to_body(self, x: np.ndarray) -> np.ndarray:
        return self.R @ x + self.t


class _Frames:
    """Bodies (ground included) and the 4.x PhysicalOffsetFrames attached to them."""

    def __init__(self, ctx: _Ctx, bodies: dict[str, ET.Element], offsets: dict[str, ET.Element]):
        self.ctx, self.bodies, self.offsets = ctx, bodies, offsets
        self._cache: dict[str, _Frame] = {}

    def resolve(self, name: str, where: str, muscle=None, depth: int = 0) -> _Frame:
        if name in self._cache:
            return self._cache[name]
        if name in self.bodies:
            frame = _Frame(name, np.eye(3), np.zeros(3))
        elif name in self.offsets and depth < 20:
            el = self.offsets[name]
            parent = _socket(el, "parent")
            if parent is None:
                raise self.ctx.error(f"expected a parent frame for PhysicalOffsetFrame {name!r}", where, muscle)
            base = self.resolve(parent, where, muscle, depth + 1)
            R = _xyz_rotation(_floats(self.ctx, el.find("orientation"), f"{name}/orientation", 3, default=[0, 0, 0]))
            t = _floats(self.ctx, el.find("translation"), f"{name}/translation", 3, default=[0, 0, 0])
            frame = _Frame(base.body, base.R @ R, base.to_body(t))
        else:
            known = ", ".join(sorted(self.bodies))
            raise self.ctx.error(f"frame {name!r} not found; bodies: {known}", where, muscle)
        self._cache[name] = frame
        return frame


# --- the reader -------------------------------------------------------------------------
def read_osim(path: str | os.PathLike, *, eye: str | None = None, name: str | None = None) -> OsimImport:
    """Read an OpenSim ``.osim`` model (see the module docstring).

    Args:
        path: the .osim file.
        eye: ``"right"`` or ``"left"`` to choose an eye when the file has muscles on
            both; default the only eye with muscles (the right one if both have them).
        name: the model's name in eomopt; default the bundled name of a bundled file,
            else the file's ``<Model name=...>``.

    Returns:
        OsimImport (``.model`` is the validated EyeModel).

    Raises:
        ProblemError: the file cannot be read or does not describe an eye eomopt can
            model; the message names the file, the element and what was expected.
    """
    path = Path(path)
    file = str(path)
    ctx = _Ctx(file)
    if eye not in (None, "right", "left"):
        raise ctx.error(f"eye must be 'right' or 'left', got {eye!r}")
    from eomopt.files import InputFileError, read_input_bytes

    try:
        data = read_input_bytes(path)  # at most MAX_INPUT_BYTES
    except InputFileError as exc:
        raise ctx.error(str(exc)) from None
    except OSError as exc:
        raise ctx.error(f"cannot read the file: {exc.strerror or exc}") from None
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise ctx.error(f"not an OpenSim model: the file is not valid XML ({exc})") from None
    if root.tag != "OpenSimDocument" or root.find("Model") is None:
        raise ctx.error(f"not an OpenSim model: expected <OpenSimDocument> holding a <Model>, found <{root.tag}>",
                        root.tag)
    try:
        version = int(root.get("Version", "0"))
    except ValueError:
        raise ctx.error(f"expected an integer document version, got {root.get('Version')!r}",
                        "OpenSimDocument") from None
    model_el = root.find("Model")
    model_name = model_el.get("name") or path.stem
    ignored: list[str] = []

    def ignore(kind: str, label: str, why: str):
        line = f"{kind} {label!r}: {why}; ignored"
        ignored.append(line)
        logger.info("%s: %s", path.name, line)

    _check_units(ctx, model_el)
    bodies, offsets, joints = _bodies_and_joints(ctx, model_el, version)
    frames = _Frames(ctx, bodies, offsets)
    muscles, springs = _forces(ctx, model_el, frames, ignore)

    eye_side, eye_body, chosen = _choose_eye(ctx, muscles, eye, bodies, ignore)
    joint = _eye_joint(ctx, joints, eye_body, frames)
    if eye_side is None:  # no r_/l_ in the names: the side the lateral rectus inserts on decides
        lr_in_ground = joint["R_parent"] @ joint["R_child"].T @ (chosen["LR"]["insertion"] - joint["t_child"])
        eye_side = "left" if lr_in_ground[2] < 0 else "right"
    frame_matrix = LEFT_EYE_FRAME if eye_side == "left" else RIGHT_EYE_FRAME
    coords = _joint_coordinates(ctx, joint, frame_matrix)

    # primary-position vectors in the eye joint's ground frame, then in eomopt's frame
    centre, R_parent = joint["centre"], joint["R_parent"]
    R_eye = R_parent @ joint["R_child"].T  # eye body orientation in ground at q = 0

    def ground(x):
        return frame_matrix @ (x - centre)

    def on_eye(x_body):
        return frame_matrix @ (R_eye @ (x_body - joint["t_child"]))

    wraps_by_name = _wrap_objects(ctx, bodies)
    eom_muscles, wraps = [], {}
    for code in MUSCLES:
        mu = chosen[code]
        wrap = _muscle_wrap(ctx, mu, wraps_by_name, eye_body)
        wraps[code] = wrap["label"]
        ground_pts = [ground(x) for x in mu["ground_points"]]
        centre_eye = on_eye(wrap["centre"])
        f0 = mu["f0"]
        eom_muscles.append(Muscle(
            name=code, origin=ground_pts[0], via_points=ground_pts[1:-1], pulley=ground_pts[-1],
            insertion=on_eye(mu["insertion"]), strength=f0 / F0_PER_STRENGTH_N, f0=f0,
            wrap_radius=wrap["radius"], wrap_centre=None if np.linalg.norm(centre_eye) < 1e-12 else centre_eye,
            optimal_length=mu["optimal_length"], tendon_slack_length=mu["tendon_slack_length"],
            pennation_angle=mu["pennation"], file=file,
        ))
    _check_anatomy(ctx, eom_muscles, chosen, eye_side)
    radius = _globe_radius([m.wrap_radius for m in eom_muscles])
    mass, inertia = _mass_and_inertia(ctx, bodies[eye_body], version, eye_body)
    stiffness, damping, cubic = _orbital_gains(ctx, springs, [c for c, _ in coords], ignore)
    _ignore_the_rest(model_el, joint, eye_body, bodies, chosen, ignore)

    digest = hashlib.sha256(data).hexdigest()[:12]
    if name is None:
        name = bundled_name(path) or model_name
    mapping = ", ".join(f"{chosen[c]['name']} → {c}" for c in MUSCLES)
    coord_text = ", ".join(f"{axis} = {'+' if s > 0 else '−'}{c}" for (axis, _, _), (c, s) in zip(FICK_AXES, coords))
    frame_text = ("(x, y, z) = (−z, x, y) of OpenSim ground, mirrored from a left eye"
                  if eye_side == "left" else "(x, y, z) = (z, x, y) of OpenSim ground")
    credits = " ".join(_text(model_el.find("credits")) .split()) if _text(model_el.find("credits")) else ""
    pubs = " ".join(_text(model_el.find("publications")).split()) if _text(model_el.find("publications")) else ""
    provenance = (
        f"OpenSim model {model_name} ({path.name}, document version {version}, sha256 {digest}), read by eomopt. "
        f"Eye: {eye_side} ({eye_body}, joint {joint['name']}). Frame: {frame_text}, less the eye joint centre; "
        f"metres. Coordinates (rad): {coord_text}. Muscles: {mapping}. "
        f"Wrap objects: {'; '.join(f'{c} {w}' for c, w in wraps.items())}. "
        f"{len(ignored)} elements ignored (controllers, constraints, markers, meshes, other forces)."
        + (f" Credits: {credits}" if credits else "") + (f" Publications: {pubs}" if pubs else "")
    )
    model = EyeModel(
        name=name, mass=mass, radius=radius, muscles=tuple(eom_muscles), wrap_mode="sphere",
        strength_mode="capacity", moment_of_inertia=inertia, orbital_stiffness=stiffness, orbital_damping=damping,
        orbital_cubic_stiffness=cubic, mirrored=eye_side == "left", source=file, provenance=provenance,
    )
    if eye_side == "left":
        logger.info("%s: a left eye, mirrored into eomopt's right-eye frame (x -> -x)", path.name)
    return OsimImport(
        model=model, file=file, model_name=model_name, document_version=version, eye=eye_side, eye_body=eye_body,
        joint=joint["name"], muscle_names={c: chosen[c]["name"] for c in MUSCLES}, coordinates=tuple(coords),
        frame=frame_matrix, centre=centre, wraps=wraps, ignored=tuple(ignored),
    )


def load_osim(path: str | os.PathLike, *, eye: str | None = None) -> EyeModel:
    """The :class:`EyeModel` of an OpenSim model (see :func:`read_osim`)."""
    return read_osim(path, eye=eye).model


# --- pieces -----------------------------------------------------------------------------
def _check_units(ctx: _Ctx, model_el):
    length = (_text(model_el.find("length_units")) or "meters").lower()
    force = (_text(model_el.find("force_units")) or "N").lower()
    if length not in ("meters", "meter", "m"):
        raise ctx.error(f"expected length units 'meters', got {length!r}", "Model/length_units")
    if force not in ("n", "newtons", "newton"):
        raise ctx.error(f"expected force units 'N', got {force!r}", "Model/force_units")


def _bodies_and_joints(ctx: _Ctx, model_el, version: int):
    """Bodies (with ground), PhysicalOffsetFrames and joints of either format generation."""
    bodies: dict[str, ET.Element] = {}
    offsets: dict[str, ET.Element] = {}
    joints: list[dict] = []
    ground = model_el.find("Ground")
    if ground is not None:
        bodies[ground.get("name") or "ground"] = ground
    for body in _objects(model_el.find("BodySet")):
        if body.tag != "Body":
            continue
        bodies[body.get("name")] = body
        # 3.x: the joint lives inside its child body
        for jt in list(_child(body, "Joint") if body.find("Joint") is not None else []):
            joints.append(dict(el=jt, child=body.get("name"), parent=_text(jt.find("parent_body")),
                               v3=True))
    for el in model_el.iter("PhysicalOffsetFrame"):
        if el.get("name"):
            offsets[el.get("name")] = el
    for jt in _objects(model_el.find("JointSet")):
        joints.append(dict(el=jt, child=_socket(jt, "child_frame"), parent=_socket(jt, "parent_frame"), v3=False))
    if "ground" not in bodies:
        raise ctx.error("expected a ground body (3.x: Body 'ground'; 4.x: <Ground>)", "Model/BodySet")
    return bodies, offsets, joints


def _path_element(mu_el):
    """The element holding a path actuator's PathPointSet (3.x: the muscle; 4.x: its GeometryPath)."""
    gp = mu_el.find("GeometryPath")
    holder = gp if gp is not None else mu_el
    return holder if holder.find("PathPointSet") is not None else None


def _forces(ctx: _Ctx, model_el, frames: _Frames, ignore):
    """Path actuators named after an eye muscle (parsed), and coordinate springs."""
    muscles, springs = [], []
    for el in _objects(model_el.find("ForceSet")):
        label = el.get("name") or el.tag
        holder = _path_element(el)
        if holder is not None:
            code, side = muscle_identity(label)
            if code is None:
                ignore(el.tag, label, "a path actuator that is not named after an extraocular muscle")
                continue
            muscles.append(_muscle(ctx, el, holder, code, side, frames, ignore))
        elif el.tag in ("SpringGeneralizedForce", "ExpressionBasedCoordinateForce"):
            springs.append(el)
        else:
            ignore(el.tag, label, "a force eomopt does not model")
    return muscles, springs


def _muscle(ctx: _Ctx, el, holder, code, side, frames: _Frames, ignore) -> dict:
    label = el.get("name") or el.tag
    where = f"ForceSet/{label}"
    disabled = (_text(el.find("isDisabled")) or "false").lower() == "true" or \
        (_text(el.find("appliesForce")) or "true").lower() == "false"
    if disabled:
        logger.info("%s: muscle %s is disabled in the file; imported all the same", Path(ctx.file).name, label)
    points = []
    for pt in _objects(holder.find("PathPointSet")):
        pname = pt.get("name") or pt.tag
        pwhere = f"{where}/PathPointSet/{pname}"
        if pt.tag != "PathPoint":
            raise ctx.error(f"expected fixed PathPoints; a {pt.tag} moves with a coordinate, which eomopt "
                            "does not model", pwhere, code)
        loc = _floats(ctx, pt.find("location"), f"{pwhere}/location", 3, muscle=code)
        body = _text(pt.find("body")) or _socket(pt, "parent_frame")
        if not body:
            raise ctx.error("expected the body (3.x <body>, 4.x socket_parent_frame) the point is on", pwhere, code)
        fr = frames.resolve(body, pwhere, code)
        points.append((fr.body, fr.to_body(loc), pwhere))
    if len(points) < 2:
        raise ctx.error(f"expected at least 2 path points (origin and insertion), found {len(points)}",
                        f"{where}/PathPointSet", code)
    on_eye = [k for k, (b, _, _) in enumerate(points) if b != "ground"]
    if not on_eye:
        raise ctx.error("expected the insertion (last path point) on the eye; every path point is on ground",
                        f"{where}/PathPointSet", code)
    n_pts = len(points)
    segment = (n_pts - 1, n_pts)  # 1-based indices, in the file's order, of the pulley → insertion segment
    if on_eye == [0]:
        points = points[::-1]  # written from insertion to origin
        on_eye, segment = [n_pts - 1], (1, 2)
    if on_eye != [n_pts - 1]:
        bad = next(k for k in on_eye if k != n_pts - 1)
        raise ctx.error("expected the origin, via points and pulley on ground and only the insertion (last path "
                        "point) on the eye", points[bad][2], code)
    wraps = _objects(holder.find("PathWrapSet"))
    params = {}
    for key, tag in (("f0", "max_isometric_force"), ("optimal_length", "optimal_fiber_length"),
                     ("tendon_slack_length", "tendon_slack_length"), ("pennation", "pennation_angle_at_optimal")):
        params[key] = _float(ctx, el.find(tag), f"{where}/{tag}", muscle=code)
    if params["f0"] is None:
        raise ctx.error("expected <max_isometric_force> (N)", f"{where}/max_isometric_force", code)
    return dict(name=label, code=code, side=side, element=el, where=where, body=points[-1][0], segment=segment,
                n_points=n_pts,
                ground_points=[x for _, x, _ in points[:-1]], insertion=points[-1][1], wraps=wraps, **params)


def _choose_eye(ctx: _Ctx, muscles: list[dict], eye, bodies, ignore):
    """(side, eye body, {code: muscle}) — the eye whose six muscles are imported."""
    if not muscles:
        raise ctx.error("no extraocular muscles found: expected path actuators named after LR, MR, SR, IR, SO, IO "
                        "(e.g. r_Lateral_Rectus)", "ForceSet")

    def side_of(mu):
        return mu["side"] or _body_side(mu["body"])

    sides = {side_of(mu) for mu in muscles}
    if eye is not None:
        wanted = [mu for mu in muscles if side_of(mu) in (eye, None)]
    elif len(sides - {None}) > 1:
        wanted = [mu for mu in muscles if side_of(mu) in ("right", None)]
    else:
        wanted = muscles
    if not wanted:
        raise ctx.error(f"no muscles of the {eye} eye found (muscle names say: "
                        f"{', '.join(sorted(s for s in sides if s))})", "ForceSet")
    for mu in muscles:
        if mu not in wanted:
            ignore(mu["element"].tag, mu["name"], f"a muscle of the other ({side_of(mu)}) eye")
    counts: dict[str, int] = {}
    for mu in wanted:
        counts[mu["body"]] = counts.get(mu["body"], 0) + 1
    eye_body = max(counts, key=counts.get)
    for mu in wanted:
        if mu["body"] != eye_body:
            raise ctx.error(f"expected the insertion on the eye body {eye_body!r}, found it on {mu['body']!r}",
                            f"{mu['where']}/PathPointSet", mu["code"])
    chosen: dict[str, dict] = {}
    for mu in wanted:
        if mu["code"] in chosen:
            raise ctx.error(f"duplicate muscles: {chosen[mu['code']]['name']!r} and {mu['name']!r} are both "
                            f"{mu['code']}; expected one of each", mu["where"], mu["code"])
        chosen[mu["code"]] = mu
    missing = [c for c in MUSCLES if c not in chosen]
    if missing:
        raise ctx.error(f"expected all six extraocular muscles on {eye_body!r}; missing {', '.join(missing)}",
                        "ForceSet", missing[0])
    side = {side_of(mu) for mu in chosen.values()} - {None}
    if len(side) > 1:
        raise ctx.error("the six muscles' names mix right and left eye", "ForceSet")
    return (side.pop() if side else None), eye_body, chosen


def _eye_joint(ctx: _Ctx, joints: list[dict], eye_body: str, frames: _Frames) -> dict:
    """The eye joint (a CustomJoint from ground to the eye body) and its frames."""
    mine = []
    for j in joints:
        child = j["child"]
        if child is None:
            continue
        if child == eye_body or (child in frames.offsets and frames.resolve(child, "JointSet").body == eye_body):
            mine.append(j)
    if not mine:
        raise ctx.error(f"no eye joint: expected a joint whose child is the eye body {eye_body!r}",
                        "JointSet" if any(not j["v3"] for j in joints) else f"BodySet/{eye_body}/Joint")
    j = mine[0]
    el = j["el"]
    jname = el.get("name") or el.tag
    where = f"joint {jname}"
    if el.tag != "CustomJoint":
        raise ctx.error(f"expected the eye joint to be a CustomJoint (three rotations in Fick order), got {el.tag}",
                        where)
    if j["v3"]:
        if (_text(el.find("reverse")) or "false").lower() == "true":
            raise ctx.error("expected <reverse> false (a reversed joint is not supported)", f"{where}/reverse")
        parent = frames.resolve(j["parent"] or "", f"{where}/parent_body")
        rp = _xyz_rotation(_floats(ctx, el.find("orientation_in_parent"), f"{where}/orientation_in_parent", 3,
                                   default=[0, 0, 0]))
        tp = _floats(ctx, el.find("location_in_parent"), f"{where}/location_in_parent", 3, default=[0, 0, 0])
        rc = _xyz_rotation(_floats(ctx, el.find("orientation"), f"{where}/orientation", 3, default=[0, 0, 0]))
        tc = _floats(ctx, el.find("location"), f"{where}/location", 3, default=[0, 0, 0])
        p_frame = _Frame(parent.body, parent.R @ rp, parent.to_body(tp))
        c_frame = _Frame(eye_body, rc, tc)
        coord_els = _objects(el.find("CoordinateSet"))
    else:
        frames_here = {f.get("name"): f for f in _objects(el.find("frames"))}
        frames.offsets.update(frames_here)  # the joint's own frames take precedence over same-named ones
        frames._cache.clear()
        p_frame = frames.resolve(j["parent"] or "", f"{where}/socket_parent_frame")
        c_frame = frames.resolve(j["child"], f"{where}/socket_child_frame")
        coord_els = list(el.find("coordinates")) if el.find("coordinates") is not None else []
    if p_frame.body != "ground":
        raise ctx.error(f"expected the eye joint's parent frame on ground (the orbit), found it on {p_frame.body!r}",
                        where)
    return dict(name=jname, el=el, where=where, R_parent=p_frame.R, centre=p_frame.t, R_child=c_frame.R,
                t_child=c_frame.t, coordinates=[c.get("name") for c in coord_els if c.tag == "Coordinate"])


def _joint_coordinates(ctx: _Ctx, joint: dict, frame: np.ndarray) -> list[tuple[str, int]]:
    """(coordinate, sign) of yaw, pitch and roll from the joint's SpatialTransform."""
    el, where = joint["el"], joint["where"]
    st = el.find("SpatialTransform")
    if st is None:
        raise ctx.error("expected a <SpatialTransform> with three rotations", f"{where}/SpatialTransform")
    axes = {ta.get("name"): ta for ta in st if ta.tag == "TransformAxis"}
    det = np.linalg.det(frame)
    out, found = [], []
    for k, (fick, target, anatomical) in enumerate(FICK_AXES, start=1):
        ta = axes.get(f"rotation{k}")
        twhere = f"{where}/SpatialTransform/rotation{k}"
        if ta is None:
            raise ctx.error("expected a TransformAxis", twhere)
        coord = _text(ta.find("coordinates")) or ""
        if not coord or len(coord.split()) != 1:
            raise ctx.error(f"expected one coordinate, got {coord!r}", f"{twhere}/coordinates")
        if coord not in joint["coordinates"]:
            raise ctx.error(f"coordinate {coord!r} is not one of the joint's ({', '.join(joint['coordinates'])})",
                            f"{twhere}/coordinates")
        _check_identity_function(ctx, ta, twhere)
        axis = _floats(ctx, ta.find("axis"), f"{twhere}/axis", 3)
        if np.linalg.norm(axis) == 0:
            raise ctx.error("expected a non-zero axis", f"{twhere}/axis")
        mapped = det * frame @ (joint["R_parent"] @ (axis / np.linalg.norm(axis)))
        found.append(_axis_word(mapped))
        sign = int(np.sign(mapped @ target))
        if abs(abs(mapped @ target) - 1.0) > _RTOL:
            order = ", ".join(f"rotation{i} about the {w} axis" for i, w in enumerate(found, start=1))
            raise ctx.error(
                "expected the rotations in Fick order — rotation1 about the superior axis (yaw, OpenSim y), "
                "rotation2 about the temporal axis (pitch, OpenSim ±z), rotation3 about the anterior axis "
                f"(roll, OpenSim x); found {order}", f"{twhere}/axis")
        out.append((coord, sign))
    for k in (1, 2, 3):
        ta = axes.get(f"translation{k}")
        if ta is None:
            continue
        twhere = f"{where}/SpatialTransform/translation{k}"
        if _text(ta.find("coordinates")):
            raise ctx.error("expected no translation of the eye (a translation axis with a coordinate)",
                            f"{twhere}/coordinates")
        func = _function(ta)
        if func is not None and func.tag == "Constant" and _float(ctx, func.find("value"), f"{twhere}/value") not in (
                None, 0.0):
            raise ctx.error("expected a constant 0 translation", f"{twhere}/value")
    if len({c for c, _ in out}) != 3:
        raise ctx.error("expected three different coordinates for the three rotations", f"{where}/SpatialTransform")
    return out


def _function(ta):
    func = ta.find("function")
    if func is not None:
        return func[0] if len(func) else None
    for child in ta:
        if child.tag not in ("coordinates", "axis"):
            return child
    return None


def _check_identity_function(ctx, ta, where):
    func = _function(ta)
    if func is None:
        return
    if func.tag != "LinearFunction":
        raise ctx.error(f"expected a LinearFunction with coefficients 1 0 (angle = coordinate), got {func.tag}",
                        f"{where}/function")
    coeffs = _floats(ctx, func.find("coefficients"), f"{where}/function/coefficients", 2)
    if not np.allclose(coeffs, [1.0, 0.0], rtol=0, atol=1e-12):
        raise ctx.error(f"expected coefficients 1 0 (angle = coordinate), got {coeffs[0]:g} {coeffs[1]:g}",
                        f"{where}/function/coefficients")


def _axis_word(v: np.ndarray) -> str:
    names = (("temporal", "nasal"), ("anterior", "posterior"), ("superior", "inferior"))
    k = int(np.argmax(np.abs(v)))
    if abs(abs(v[k]) - 1.0) > 1e-6:
        return "oblique (" + ", ".join(f"{x:.3g}" for x in v) + ")"
    return names[k][0 if v[k] > 0 else 1]


def _wrap_objects(ctx: _Ctx, bodies: dict[str, ET.Element]) -> dict[str, tuple[str, ET.Element]]:
    out = {}
    for bname, body in bodies.items():
        for w in _objects(body.find("WrapObjectSet")):
            out[w.get("name")] = (bname, w)
    return out


def _muscle_wrap(ctx: _Ctx, mu: dict, wraps_by_name: dict, eye_body: str) -> dict:
    code, where = mu["code"], f"{mu['where']}/PathWrapSet"
    if len(mu["wraps"]) != 1:
        raise ctx.error(f"expected exactly one PathWrap over the eye's wrap sphere, found {len(mu['wraps'])}",
                        where, code)
    pw = mu["wraps"][0]
    wname = _text(pw.find("wrap_object"))
    if not wname or wname not in wraps_by_name:
        known = ", ".join(sorted(n for n in wraps_by_name if n)) or "none"
        raise ctx.error(f"missing wrap object {wname!r}; the file's wrap objects: {known}", f"{where}/wrap_object",
                        code)
    rng = _floats(ctx, pw.find("range"), f"{where}/range", 2, muscle=code, default=[-1, -1])
    first, last = (1 if rng[0] < 1 else rng[0]), (mu["n_points"] if rng[1] < 1 else rng[1])
    lo, hi = mu["segment"]
    if not (first <= lo and last >= hi):
        raise ctx.error(f"expected the wrap range to include the segment from the pulley to the insertion (points "
                        f"{lo}–{hi}), got {rng[0]:g} {rng[1]:g}", f"{where}/range", code)
    body, w = wraps_by_name[wname]
    wwhere = f"WrapObjectSet/{wname}"
    if body != eye_body:
        raise ctx.error(f"expected the wrap object on the eye body {eye_body!r}, found it on {body!r}", wwhere, code)
    if (_text(w.find("active")) or "true").lower() != "true":
        raise ctx.error("expected an active wrap object", f"{wwhere}/active", code)
    quadrant = (_text(w.find("quadrant")) or "all").lower()
    if quadrant not in ("all", ""):
        raise ctx.error(f"expected quadrant 'all' (eomopt wraps on the whole sphere), got {quadrant!r}",
                        f"{wwhere}/quadrant", code)
    centre = _floats(ctx, w.find("translation"), f"{wwhere}/translation", 3, muscle=code, default=[0, 0, 0])
    if w.tag == "WrapSphere":
        radius = _float(ctx, w.find("radius"), f"{wwhere}/radius", muscle=code)
        if radius is None or radius <= 0:
            raise ctx.error("expected a positive <radius>", f"{wwhere}/radius", code)
        label = f"WrapSphere {wname!r} (r = {radius * 1e3:.6g} mm)"
    elif w.tag == "WrapEllipsoid":
        dims = _floats(ctx, w.find("dimensions"), f"{wwhere}/dimensions", 3, muscle=code)
        if np.any(dims <= 0) or np.ptp(dims) > _RTOL * np.max(dims):
            raise ctx.error(f"non-spherical ellipsoid (dimensions {' '.join(f'{d:g}' for d in dims)} m): expected "
                            "equal axes, a sphere; eomopt wraps on spheres only", f"{wwhere}/dimensions", code)
        radius = float(dims[0])
        label = f"WrapEllipsoid {wname!r} with equal axes (read as a sphere, r = {radius * 1e3:.6g} mm)"
    else:
        raise ctx.error(f"expected a WrapSphere or a WrapEllipsoid with equal axes, got {w.tag}", wwhere, code)
    return dict(radius=radius, centre=centre, label=label)


def _check_anatomy(ctx: _Ctx, muscles: list[Muscle], chosen: dict, side: str | None):
    """LR inserts temporally, MR nasally, SR above, IR below: the frame mapping fits the anatomy."""
    ins = {m.name: m.insertion for m in muscles}
    checks = (("LR", 0, +1, "temporal"), ("MR", 0, -1, "nasal"), ("SR", 2, +1, "superior"),
              ("IR", 2, -1, "inferior"))
    for code, axis, sign, word in checks:
        if np.sign(ins[code][axis]) != sign:
            eye = side or "right"
            raise ctx.error(
                f"the insertion of {chosen[code]['name']!r} is not {word} in the {eye}-eye frame eomopt derives "
                "from OpenSim's ground frame (x anterior, y superior, z to the right); expected a model in that "
                "frame" + ("" if side else " (name the side with an r_ or l_ prefix for a left eye)"),
                f"{chosen[code]['where']}/PathPointSet", code)


def _globe_radius(radii: list[float]) -> float:
    """The most common wrap radius (ties: the first, LR's)."""
    values, counts = np.unique(np.round(radii, 12), return_counts=True)
    best = values[counts == counts.max()]
    return float(next(r for r in radii if np.round(r, 12) in best))


def _mass_and_inertia(ctx: _Ctx, body: ET.Element, version: int, name: str) -> tuple[float, float | None]:
    where = f"BodySet/{name}"
    mass = _float(ctx, body.find("mass"), f"{where}/mass")
    if mass is None:
        raise ctx.error("expected the eye's <mass> (kg)", f"{where}/mass")
    com = _floats(ctx, body.find("mass_center"), f"{where}/mass_center", 3, default=[0, 0, 0])
    if np.linalg.norm(com) > 1e-9:
        raise ctx.error(f"expected the centre of mass at the eye's centre, got ({' '.join(f'{c:g}' for c in com)}) m",
                        f"{where}/mass_center")
    if body.find("inertia") is not None:
        six = _floats(ctx, body.find("inertia"), f"{where}/inertia", 6)
    elif body.find("inertia_xx") is not None:
        six = np.array([_float(ctx, body.find(f"inertia_{k}"), f"{where}/inertia_{k}", default=0.0)
                        for k in ("xx", "yy", "zz", "xy", "xz", "yz")])
    else:
        return mass, None
    diag, off = six[:3], six[3:]
    if np.ptp(diag) > _RTOL * np.max(np.abs(diag)) or np.any(np.abs(off) > _RTOL * np.max(np.abs(diag))):
        raise ctx.error(f"expected an isotropic inertia (Ixx = Iyy = Izz, no products), got "
                        f"{' '.join(f'{v:g}' for v in six)} kg·m²; eomopt's globe turns like a sphere",
                        f"{where}/inertia")
    return mass, float(diag[0])


def _terms(text: str) -> list[str]:
    """Split a sum at its top-level + and − signs (not those of an exponent such as 1e-3)."""
    out, start = [], 0
    for k in range(1, len(text)):
        if text[k] in "+-" and not (text[k - 1] in "eE" and k >= 2 and (text[k - 2].isdigit() or text[k - 2] == ".")):
            if text[k - 1] not in "*^":
                out.append(text[start:k])
                start = k
    out.append(text[start:])
    return [t for t in out if t]


def _polynomial(expr: str) -> dict[str, float] | None:
    """Coefficients of an ExpressionBasedCoordinateForce expression that is a sum of products of
    numbers, q, q^n and qdot: {"q": …, "q^3": …, "qdot": …}; None if it is anything else."""
    text = expr.replace(" ", "")
    if not text or "(" in text or "/" in text:
        return None
    out: dict[str, float] = {}
    for term in _terms(text):
        coef = -1.0 if term[0] == "-" else 1.0
        body = term.lstrip("+-")
        power_q = power_qdot = 0
        for factor in body.split("*"):
            if factor == "q":
                power_q += 1
            elif factor == "qdot":
                power_qdot += 1
            elif re.fullmatch(r"q\^\d+", factor):
                power_q += int(factor[2:])
            else:
                try:
                    coef *= float(factor)
                except ValueError:
                    return None
        key = "q" * (power_q == 1) + (f"q^{power_q}" if power_q > 1 else "") + "qdot" * (power_qdot == 1) + (
            f"qdot^{power_qdot}" if power_qdot > 1 else "")
        out[key or "1"] = out.get(key or "1", 0.0) + coef
    return out


def _orbital_gains(ctx: _Ctx, springs: list, coords: list[str], ignore) -> tuple[float | None, float | None, float | None]:
    """(k_p, k_v, k_c) from one spring per eye coordinate, equal on the three; (None, None, None) without
    springs. k_c (N·m/rad³) is None for a spring without a cubic term (a SpringGeneralizedForce: 0)."""
    per: dict[str, tuple[float, float, ET.Element]] = {}
    for el in springs:
        label = el.get("name") or el.tag
        where = f"ForceSet/{label}"
        coord = _text(el.find("coordinate"))
        disabled = (_text(el.find("isDisabled")) or "false").lower() == "true" or \
            (_text(el.find("appliesForce")) or "true").lower() == "false"
        if coord not in coords:
            ignore(el.tag, label, f"a force on coordinate {coord!r}, not one of the eye's")
            continue
        if disabled:
            ignore(el.tag, label, "disabled in the file")
            continue
        if el.tag == "SpringGeneralizedForce":
            k = _float(ctx, el.find("stiffness"), f"{where}/stiffness", default=0.0)
            c = _float(ctx, el.find("viscosity"), f"{where}/viscosity", default=0.0)
            rest = _float(ctx, el.find("rest_length"), f"{where}/rest_length", default=0.0)
            if rest != 0.0:
                raise ctx.error(f"expected the spring at rest at primary position (rest_length 0), got {rest:g}",
                                f"{where}/rest_length")
            cubic = 0.0
        else:
            expr = _text(el.find("expression")) or ""
            poly = _polynomial(expr)
            if poly is None or any(key not in ("q", "qdot", "q^2", "q^3", "q^5") for key in poly):
                ignore(el.tag, label, f"expression {expr!r} is not a polynomial in q and qdot eomopt can read")
                continue
            k, c, cubic = -poly.get("q", 0.0), -poly.get("qdot", 0.0), -poly.get("q^3", 0.0)
            higher = {key: v for key, v in poly.items() if key not in ("q", "qdot", "q^3")}
            if higher:
                ignore(f"{el.tag} term", label, "terms " + ", ".join(
                    f"{v:g}·{key}" for key, v in higher.items()) + " (eomopt's orbital load is "
                    "T = −k_p θ − k_c |θ|² θ − k_v ω)")
        if coord in per:
            raise ctx.error(f"two orbital forces on coordinate {coord!r}; expected one", where)
        per[coord] = (k, c, cubic, el)
    if not per:
        return None, None, None
    if set(per) != set(coords):
        missing = ", ".join(c for c in coords if c not in per)
        raise ctx.error(f"orbital springs on some eye coordinates only (none on {missing}); expected one per "
                        "coordinate, as eomopt's orbital load is isotropic", "ForceSet")
    ks = {round(v[0], 15) for v in per.values()}
    cs = {round(v[1], 15) for v in per.values()}
    kc = {round(v[2], 15) for v in per.values()}
    if len(ks) > 1 or len(cs) > 1 or len(kc) > 1:
        raise ctx.error("orbital springs differ between the eye coordinates; expected equal stiffness and viscosity "
                        "(eomopt's orbital load is isotropic)", "ForceSet")
    k, c, cubic = next(iter(per.values()))[:3]
    if k < 0 or c < 0 or cubic < 0:
        raise ctx.error(f"expected a restoring orbital load (stiffness, viscosity, cubic stiffness >= 0), got "
                        f"{k:g}, {c:g}, {cubic:g}", "ForceSet")
    return k, c, cubic


def _ignore_the_rest(model_el, joint: dict, eye_body: str, bodies: dict, chosen: dict, ignore):
    """One logged line per element eomopt does not model."""
    for set_tag in ("ControllerSet", "ConstraintSet", "MarkerSet", "ContactGeometrySet", "ProbeSet", "ComponentSet"):
        for el in _objects(model_el.find(set_tag)):
            ignore(el.tag, el.get("name") or el.tag, f"{set_tag} element")
    for name in bodies:
        if name not in ("ground", eye_body):
            ignore("Body", name, "a body other than the eye and ground")
    for jt in model_el.iter():
        if jt.tag.endswith("Joint") and jt is not joint["el"] and jt.get("name"):
            ignore(jt.tag, jt.get("name"), "a joint other than the eye's")
    for el in model_el.iter():
        if el.tag == "Mesh":
            ignore("Mesh", _text(el.find("mesh_file")) or el.get("name"), "display geometry")
        elif el.tag == "DisplayGeometry":
            ignore("DisplayGeometry", _text(el.find("geometry_file")) or "?", "display geometry")
