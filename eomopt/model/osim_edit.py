"""Edits of an OpenSim ``.osim`` file, for validating eomopt against OpenSim itself.

* :func:`edit_osim` with ``for_opensim=True`` makes an early-4.0 file (such as the UPAT
  v4 model) loadable by OpenSim 4.6: relative socket paths (``../r_eye``,
  ``../../../ground``) become absolute (``/bodyset/r_eye``, ``/ground``), and the
  controllers (a plugin such as ``FixationController`` that OpenSim cannot load without
  its library; they do not change any path) are removed.
* ``sphere=True`` replaces each ``WrapEllipsoid`` with equal axes by a ``WrapSphere`` of
  that radius (OpenSim's ellipsoid algorithm is only about 1e-5 m close to a sphere's
  exact path); ``radius`` sets every wrap object's radius; ``move`` shifts path points.

The standard library's ElementTree writes the file; comments are dropped.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from eomopt.errors import ProblemError


def _absolute_socket_paths(root: ET.Element) -> None:
    model = root.find("Model")
    bodies = {b.get("name") for b in model.iter("Body")}
    ground = model.find("Ground")
    ground_name = ground.get("name") if ground is not None else "ground"
    joint_frames = {}
    for jt in model.iter():
        frames = jt.find("frames") if jt.tag.endswith("Joint") else None
        if frames is not None:
            for fr in frames.iter("PhysicalOffsetFrame"):
                joint_frames[fr.get("name")] = f"/jointset/{jt.get('name')}/{fr.get('name')}"
    for el in model.iter():
        if not el.tag.startswith("socket_") or not el.text or not el.text.strip():
            continue
        text = el.text.strip()
        if text.startswith("/") or set(text) <= {".", "/"}:
            continue  # already absolute, or the owner itself ("..")
        last = text.rstrip("/").split("/")[-1]
        if last in bodies:
            el.text = f"/bodyset/{last}"
        elif last == ground_name:
            el.text = f"/{ground_name}"
        elif last in joint_frames:
            el.text = joint_frames[last]


def edit_osim(src: str | os.PathLike, dst: str | os.PathLike, *, for_opensim: bool = True, sphere: bool = False,
              radius: float | None = None, move: dict[str, tuple[float, float, float]] | None = None) -> Path:
    """Write an edited copy of an .osim file.

    Args:
        src: the model file.
        dst: where to write the copy.
        for_opensim: make a 4.x file loadable by OpenSim 4.6 (absolute socket paths, no
            controllers); a 3.x file only loses its controllers.
        sphere: replace every WrapEllipsoid with equal axes by a WrapSphere of that radius.
        radius: set the radius (m) of every WrapSphere and WrapEllipsoid (all three axes).
        move: ``"MUSCLE/POINT"`` (the muscle's and the path point's names; point names
            alone need not be unique) → displacement (m) added to its location, in the
            frame of the body it is on (OpenSim's axes).

    Returns:
        ``dst``.

    Raises:
        ProblemError: ``src`` is not XML, or ``move`` names a path point that is not there.
    """
    try:
        tree = ET.parse(src)
    except ET.ParseError as exc:
        raise ProblemError(f"not an OpenSim model: the file is not valid XML ({exc})", file=src) from None
    root = tree.getroot()
    if for_opensim:
        for cs in root.iter("ControllerSet"):
            objs = cs.find("objects")
            for c in list(objs if objs is not None else []):
                objs.remove(c)
        if int(root.get("Version", "0")) >= 30500:
            _absolute_socket_paths(root)
    for w in list(root.iter("WrapEllipsoid")) + list(root.iter("WrapSphere")):
        if w.tag == "WrapEllipsoid":
            dims = [float(v) for v in w.find("dimensions").text.split()]
            if sphere:
                if max(dims) - min(dims) > 1e-12 * max(dims):
                    raise ProblemError(f"WrapEllipsoid {w.get('name')!r} has unequal axes {dims}; not a sphere",
                                       file=src, field="dimensions")
                w.tag = "WrapSphere"
                w.remove(w.find("dimensions"))
                ET.SubElement(w, "radius").text = repr(dims[0] if radius is None else float(radius))
            elif radius is not None:
                w.find("dimensions").text = " ".join([repr(float(radius))] * 3)
        elif radius is not None:
            w.find("radius").text = repr(float(radius))
    if move:
        points = {}
        for force_set in root.iter("ForceSet"):
            for force in force_set.iter():
                if force.find("PathPointSet") is not None or force.find("GeometryPath") is not None:
                    for pt in force.iter("PathPoint"):
                        points[f"{force.get('name')}/{pt.get('name')}"] = pt
        for name, delta in move.items():
            if name not in points:
                raise ProblemError(f"no PathPoint {name!r} (expected MUSCLE/POINT)", file=src, field="PathPointSet")
            loc = points[name].find("location")
            xyz = np.array([float(v) for v in loc.text.split()]) + np.asarray(delta, dtype=float)
            loc.text = " ".join(repr(float(v)) for v in xyz)
    dst = Path(dst)
    tree.write(dst, encoding="UTF-8", xml_declaration=True)
    return dst
