"""Import a CASPR model (``*_bodies.xml`` + ``*_cables.xml``) as a cablekit robot.

CASPR (Lau et al., the MATLAB "Cable-robot Analysis and Simulation Platform for Research",
``github.com/darwinlau/CASPR``) describes a robot in two files under
``data/model_config/models``:

- the **bodies** file, ``<bodies_system><links><link_rigid num="1" name="...">`` with a
  ``<joint type="..." q_initial="..."/>``, ``<physical>`` (``<mass>``, ``<com_location>``,
  ``<end_location>``, ``<inertia ref="com|joint">`` with ``Ixx`` ... ``Iyz``) and
  ``<parent><num>0</num><location>x y z</location></parent>``;
- the **cables** file, ``<cables default_cable_set="ID">`` holding ``<cable_set id="ID">``
  elements, each with ``<cable_ideal>`` or ``<cable_linear_spring>`` elements: a ``name``,
  an ``attachment_reference`` (``joint`` or ``com``), ``<properties>`` (``<force_min>``,
  ``<force_max>``, ``<K>`` for springs) and two ``<attachment>``\\ s, each a ``<link>``
  number (0: the base) and a ``<location>``.

The conventions, read from CASPR's sources (``src/Model``): a link's frame sits at its joint;
its origin is ``parent location + joint translation`` in the base frame; ``com_location`` is
the centre of mass in the link frame; an attachment on link 1 is in the link frame for
``attachment_reference="joint"`` and relative to the centre of mass for ``"com"``
(``CableAttachmentPoint``: ``r_PA = r_PG + r_GA``); ``<inertia ref="joint">`` is about the
joint and is moved to the centre of mass with the parallel-axis theorem
(``BodyModelRigid.LoadXmlObj``); ``SPATIAL_EULER_XYZ`` orientations are
``R = Rx(a) Ry(b) Rz(c)`` (``SphericalEulerXYZ.RelRotationMatrix``); ``PLANAR_XZ`` turns
about +y, ``PLANAR_YZ`` about +x, ``PLANAR_XY`` about +z; gravity is 9.81 m/s^2 along -z of
the base (``SystemModelBodies``: ``G_b = R_0k^T [0; 0; -m g]``).

cablekit's platform reference point P is the link frame's origin (the joint). See
``docs/interop.md`` for the field-by-field table and what cannot be represented.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..inputs import input_path, printable, read_xml
from ..model.io import parse_spec
from ..model.robot import Robot
from ..model.spec import RobotSpec
from ..spatial import rpy_from_rotation
from ._xml import XmlProblem, child, element_label, number, vector

__all__ = ["CASPR_JOINTS", "CASPR_GRAVITY", "import_caspr", "rotation_from_caspr_euler_xyz"]

CASPR_GRAVITY = 9.81
"""CASPR's gravity constant (m/s^2), along -z of the base frame."""

CASPR_JOINTS = {
    "T_XYZ": "point or translational",
    "P_XY": "planar-point (xy)",
    "P_XZ": "planar-point (xz)",
    "PLANAR_XY": "planar (xy)",
    "PLANAR_XZ": "planar (xz)",
    "PLANAR_YZ": "planar (yz)",
    "SPATIAL_EULER_XYZ": "spatial",
}
"""The CASPR joint types that are cablekit motions, and the motion each becomes."""

_CABLE_MODELS = ("cable_ideal", "cable_linear_spring")


def rotation_from_caspr_euler_xyz(angles) -> np.ndarray:
    """CASPR's XYZ-Euler rotation ``R = Rx(a) Ry(b) Rz(c)``, shape (..., 3, 3).

    Parameters
    ----------
    angles : array_like, shape (..., 3)
        ``a, b, c`` (rad), CASPR's ``q(4:6)`` of a ``SPATIAL_EULER_XYZ`` joint.
    """
    a = np.asarray(angles, dtype=float)
    ca, sa = np.cos(a[..., 0]), np.sin(a[..., 0])
    cb, sb = np.cos(a[..., 1]), np.sin(a[..., 1])
    cc, sc = np.cos(a[..., 2]), np.sin(a[..., 2])
    one, zero = np.ones_like(ca), np.zeros_like(ca)
    rx = np.stack([one, zero, zero, zero, ca, -sa, zero, sa, ca], -1).reshape(a.shape[:-1] + (3, 3))
    ry = np.stack([cb, zero, sb, zero, one, zero, -sb, zero, cb], -1).reshape(a.shape[:-1] + (3, 3))
    rz = np.stack([cc, -sc, zero, sc, cc, zero, zero, zero, one], -1).reshape(a.shape[:-1] + (3, 3))
    return rx @ ry @ rz


def _links(root, err: XmlProblem):
    if root.tag == "links":
        links = root
    else:
        links = root.find("links")
        if links is None:
            raise err(f"<{root.tag}>", "missing <links>: not a CASPR bodies file")
    for tag in ("operational_spaces", "operational_set", "op_set"):
        op = root.find(f".//{tag}")
        if op is not None:
            raise err(
                element_label(op),
                "CASPR operational spaces are not supported by cablekit (its poses are the "
                "platform's own coordinates); remove them from the bodies file",
            )
    bodies = list(links)
    for el in bodies:
        if el.tag != "link_rigid":
            raise err(
                element_label(el),
                f"unsupported link type <{printable(el.tag, 40)}>; cablekit imports one "
                "<link_rigid>",
            )
    if not bodies:
        raise err("<links>", "no <link_rigid>: the model has no moving body")
    if len(bodies) > 1:
        names = ", ".join(element_label(b) for b in bodies)
        raise err(
            "<links>",
            f"{len(bodies)} links ({names}): multi-link (serial) cable robots are not "
            "supported; cablekit imports single-body models",
        )
    return bodies[0]


def _inertia_at_com(phys, mass, com, where, err) -> list[list[float]]:
    el = child(phys, "inertia", where, err)
    ref = el.attrib.get("ref")
    w = f"{where}/<inertia>"
    if ref not in ("com", "joint"):
        raise err(w, f"attribute 'ref': expected 'com' or 'joint', got {ref!r}")
    val = {}
    for k in ("Ixx", "Iyy", "Izz", "Ixy", "Ixz", "Iyz"):
        val[k] = number(child(el, k, w, err).text, f"{w}/<{k}>", k, err)
    m = np.array(
        [
            [val["Ixx"], val["Ixy"], val["Ixz"]],
            [val["Ixy"], val["Iyy"], val["Iyz"]],
            [val["Ixz"], val["Iyz"], val["Izz"]],
        ]
    )
    if ref == "joint":
        c = np.asarray(com)
        m = m - mass * (float(c @ c) * np.eye(3) - np.outer(c, c))
    return m.tolist()


def _cable_set(root, cable_set, err: XmlProblem):
    if root.tag != "cables":
        raise err(f"<{root.tag}>", "expected <cables> at the top: not a CASPR cables file")
    sets = root.findall("cable_set")
    ids = [s.attrib.get("id", "") for s in sets]
    wanted = cable_set if cable_set is not None else root.attrib.get("default_cable_set")
    if wanted is None:
        if len(sets) != 1:
            raise err("<cables>", f"no default_cable_set; choose one of the cable sets {ids}")
        wanted = ids[0]
    for s, i in zip(sets, ids, strict=True):
        if i == wanted:
            return s, wanted, ids
    what = "cable set" if cable_set is not None else "default_cable_set"
    raise err("<cables>", f"{what} {wanted!r} does not exist; the cable sets are {ids}")


def _anchor_on_link(att, ref, com, where, err):
    link = number(child(att, "link", where, err).text, f"{where}/<link>", "link", err)
    loc = vector(child(att, "location", where, err).text, 3, f"{where}/<location>", "location", err)
    if link not in (0.0, 1.0):
        raise err(
            f"{where}/<link>",
            f"references link {printable(str(link).removesuffix('.0'), 20)}, which the bodies "
            "file does not define (links: 0 = the base, 1 = the platform)",
        )
    if link == 1.0 and ref == "com":
        loc = (np.asarray(loc) + np.asarray(com)).tolist()
    return int(link), loc


def import_caspr(
    bodies,
    cables,
    *,
    cable_set: str | None = None,
    stiffness: float | None = None,
    drum_radius: float | None = None,
    name: str | None = None,
) -> RobotSpec:
    """Read a CASPR model (bodies and cables files) as a robot description.

    Parameters
    ----------
    bodies, cables : path-like
        CASPR's ``*_bodies.xml`` and ``*_cables.xml``.
    cable_set : str, optional
        The ``<cable_set id>`` to import; default the file's ``default_cable_set``.
    stiffness : float, optional
        Axial stiffness EA (N) of the cables CASPR models as rigid (``<cable_ideal>``);
        without it they carry none (the analyses that need one, the elastic simulation and
        the MJCF export, name the missing field). ``<cable_linear_spring>`` gives its own
        ``K``.
    drum_radius : float, optional
        Radius of every drum (m): CASPR models have no drums. Without it the robot file has
        none either (the analyses that need drum or motor angles name the missing field).
    name : str, optional
        The robot's name; default the bodies file's name without ``_bodies.xml``.

    Returns
    -------
    RobotSpec
        Validated; ``cablekit.model.io.spec_to_yaml`` writes it as a robot file.

    Raises
    ------
    InputFileError
        Malformed or unsafe XML, or an element cablekit cannot represent (several links,
        an unsupported joint or cable model, operational spaces, a cable set or link that
        does not exist, routing through more than two points), naming the file and element.
    RobotDefinitionError
        A robot cablekit's checks refuse.
    """
    bpath, cpath = input_path(bodies, "CASPR bodies file"), input_path(cables, "CASPR cables file")
    bsrc, csrc = printable(bpath, 300), printable(cpath, 300)
    berr, cerr = XmlProblem(bsrc), XmlProblem(csrc)
    broot = read_xml(bpath, what="CASPR bodies file")
    croot = read_xml(cpath, what="CASPR cables file")

    link = _links(broot, berr)
    where = element_label(link, "name", "num")
    if link.attrib.get("num", "1").strip() != "1":
        raise berr(
            where, f"attribute 'num': expected 1 for the only link, got {link.attrib['num']!r}"
        )
    joint = child(link, "joint", where, berr)
    jtype = joint.attrib.get("type", "")
    jwhere = f"{where}/<joint type={jtype!r}>"
    if jtype not in CASPR_JOINTS:
        raise berr(
            jwhere,
            f"joint type {printable(jtype, 40)!r} is not a cablekit motion; supported: "
            + ", ".join(f"{k} ({v})" for k, v in CASPR_JOINTS.items()),
        )
    q = [number(x, jwhere, "q_initial", berr) for x in joint.attrib.get("q_initial", "").split()]
    n_q = {"T_XYZ": 3, "P_XY": 2, "P_XZ": 2, "SPATIAL_EULER_XYZ": 6}.get(jtype, 3)
    if len(q) != n_q:
        raise berr(jwhere, f"q_initial: expected {n_q} numbers for {jtype}, got {len(q)}")
    phys = child(link, "physical", where, berr)
    pw = f"{where}/<physical>"
    mass = number(child(phys, "mass", pw, berr).text, f"{pw}/<mass>", "mass", berr)
    com = vector(
        child(phys, "com_location", pw, berr).text, 3, f"{pw}/<com_location>", "com_location", berr
    )
    parent = child(link, "parent", where, berr)
    parent_num = number(
        child(parent, "num", f"{where}/<parent>", berr).text, f"{where}/<parent>/<num>", "num", berr
    )
    if parent_num != 0:
        raise berr(
            f"{where}/<parent>/<num>",
            f"references body {printable(str(parent_num).removesuffix('.0'), 20)}, which is not "
            "defined (the only parent of a single-body model is the base, 0)",
        )
    origin = vector(
        child(parent, "location", f"{where}/<parent>", berr).text,
        3,
        f"{where}/<parent>/<location>",
        "location",
        berr,
    )

    cset, set_id, _ = _cable_set(croot, cable_set, cerr)
    cables_out = []
    for c in cset:
        cw = f"<cable_set id={set_id!r}>/{element_label(c)}"
        if c.tag not in _CABLE_MODELS:
            raise cerr(
                cw,
                f"unsupported cable model <{printable(c.tag, 40)}>; cablekit imports "
                + " and ".join(f"<{t}>" for t in _CABLE_MODELS),
            )
        ref = c.attrib.get("attachment_reference")
        if ref not in ("joint", "com"):
            raise cerr(cw, f"attachment_reference: expected 'joint' or 'com', got {ref!r}")
        props = child(c, "properties", cw, cerr)
        fmin = number(
            child(props, "force_min", cw, cerr).text, f"{cw}/<force_min>", "force_min", cerr
        )
        fmax = number(
            child(props, "force_max", cw, cerr).text, f"{cw}/<force_max>", "force_max", cerr
        )
        entry = {
            "name": c.attrib.get("name") or f"cable {len(cables_out) + 1}",
            "tension_limits": [fmin, fmax],
        }
        if c.tag == "cable_linear_spring":
            entry["stiffness"] = number(child(props, "K", cw, cerr).text, f"{cw}/<K>", "K", cerr)
        atts = child(c, "attachments", cw, cerr).findall("attachment")
        if len(atts) != 2:
            raise cerr(
                f"{cw}/<attachments>",
                f"{len(atts)} attachments: cablekit cables run straight from one exit point "
                "to one anchor (2 attachments, one on link 0 and one on link 1)",
            )
        ends = {}
        for k, att in enumerate(atts):
            aw = f"{cw}/<attachment> {k + 1}"
            lk, loc = _anchor_on_link(att, ref, com, aw, cerr)
            if lk in ends:
                raise cerr(
                    aw,
                    f"both attachments are on link {lk}; one must be on the base (0) "
                    "and one on the platform (1)",
                )
            ends[lk] = loc
        entry["exit"], entry["anchor"] = ends[0], ends[1]
        cables_out.append(entry)
    if not cables_out:
        raise cerr(f"<cable_set id={set_id!r}>", "the cable set holds no cables")

    anchors = np.array([c["anchor"] for c in cables_out])
    platform: dict = {"mass": mass}
    home: dict = {}
    o = np.asarray(origin, dtype=float)
    gravity = [0.0, 0.0, -CASPR_GRAVITY]
    point_like = not np.any(anchors) and not np.any(com)
    if jtype == "T_XYZ":
        platform["motion"] = "point" if point_like else "translational"
        home["position"] = (o + q).tolist()
    elif jtype in ("P_XY", "P_XZ"):
        if np.any(anchors):
            raise cerr(
                f"<cable_set id={set_id!r}>",
                f"{jtype} is a translating point mass in cablekit (planar-point): every "
                "platform attachment must be at the link origin (0 0 0)",
            )
        plane = jtype[2:].lower()
        platform.update(motion="planar-point", plane=plane)
        p = o.copy()
        p[[0, 1] if plane == "xy" else [0, 2]] += q
        home["position"] = p.tolist()
    elif jtype.startswith("PLANAR_"):
        plane = jtype[-2:].lower()
        platform.update(motion="planar", plane=plane)
        axes = {"xy": [0, 1, 2], "xz": [0, 2, 1], "yz": [1, 2, 0]}[plane]
        p = o.copy()
        p[axes[:2]] += q[:2]
        home["position"] = p.tolist()
        # The planar angle is a turn about the plane's normal: yaw (xy), pitch (xz), roll (yz).
        home["rpy"] = [0.0, 0.0, 0.0]
        home["rpy"][{"xy": 2, "xz": 1, "yz": 0}[plane]] = q[2]
    else:  # SPATIAL_EULER_XYZ
        platform["motion"] = "spatial"
        home["position"] = (o + q[:3]).tolist()
        home["rpy"] = rpy_from_rotation(rotation_from_caspr_euler_xyz(q[3:])).tolist()
    if platform["motion"] in ("planar-point", "planar"):
        normal = {"xy": 2, "xz": 1, "yz": 0}[platform["plane"]]
        # CASPR's gravity is along -z: in an x-z or y-z plane it pulls in the plane; normal to
        # an x-y plane it does no work on the planar motion (the plane carries it).
        if normal == 2:
            gravity = [0.0, 0.0, 0.0]
    if platform["motion"] not in ("point", "planar-point"):
        platform["center_of_mass"] = list(com)
        platform["inertia"] = _inertia_at_com(phys, mass, com, pw, berr)
    defaults: dict = {}
    if stiffness is not None:
        defaults["stiffness"] = float(stiffness)
    if drum_radius is not None:
        defaults["drum_radius"] = float(drum_radius)
    stem = bpath.name.removesuffix(".xml").removesuffix("_bodies") or "caspr-robot"
    data = {
        "name": name or stem,
        "description": (
            f"Imported from the CASPR model {bpath.name} + {cpath.name} (cable set "
            f"{set_id!r}, joint {jtype}, link {link.attrib.get('name', '1')!r})."
        ),
        "gravity": gravity,
        "platform": platform,
        "home": home,
        "cable_defaults": defaults,
        "cables": cables_out,
    }
    spec = parse_spec(data, f"{bsrc} + {csrc}")
    _compile_check(spec, f"{bsrc} + {csrc}")
    return spec


def _compile_check(spec: RobotSpec, source: str) -> None:
    """Compile once, so that a robot cablekit refuses is reported against the CASPR files."""

    Robot.from_spec(spec, source=source)


def caspr_stem(path) -> str:
    """A CASPR model's name from its bodies file (``IPAnema_1_bodies.xml`` -> ``IPAnema_1``)."""
    return Path(path).name.removesuffix(".xml").removesuffix("_bodies")
