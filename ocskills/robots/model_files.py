"""The committed robot description files (``models/{name}.urdf``): write, load and validate.

Every URDF under ``models/`` is generated from the robot's :class:`PlanarChainSpec`
(:func:`write_models`); a test checks that the committed files equal ``spec.to_urdf()``, so the
files never drift from the one source of truth.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

from ocskills.core.exceptions import ModelError, UnknownNameError
from ocskills.core.io import atomic_write_bytes
from ocskills.paths import models_dir
from ocskills.robots.catalog import ROBOTS, robot_spec
from ocskills.robots.chain_spec import PlanarChainSpec


def write_models(folder: str | os.PathLike[str] | None = None) -> list[Path]:
    """Write ``{folder}/{name}.urdf`` for every built-in robot, atomically.

    Parameters
    ----------
    folder : path, optional
        Target folder; defaults to :func:`ocskills.paths.models_dir`.

    Returns
    -------
    list of Path
        The files written, in the order of :data:`ocskills.robots.catalog.ROBOTS`.
    """
    target = Path(folder) if folder is not None else models_dir()
    written = []
    for name in ROBOTS:
        text = robot_spec(name).to_urdf()
        written.append(atomic_write_bytes(target / f"{name}.urdf", text.encode("utf-8")))
    return written


def load_urdf_text(name_or_path: str | os.PathLike[str]) -> str:
    """The URDF text of a built-in robot (by name) or of a file (by path).

    A string without a path separator and without the ``.urdf`` suffix is taken as a robot
    name and read from ``models_dir()/{name}.urdf``.

    Raises
    ------
    UnknownNameError
        For a name that is not a built-in robot.
    ModelError
        If the file does not exist or cannot be read.
    """
    raw = os.fspath(name_or_path)
    is_name = (
        isinstance(name_or_path, str) and os.sep not in raw and "/" not in raw
        and not raw.endswith(".urdf")
    )
    if is_name:
        if raw not in ROBOTS:
            raise UnknownNameError("robot", raw, ROBOTS)
        path = models_dir() / f"{raw}.urdf"
    else:
        path = Path(raw)
    if not path.is_file():
        raise ModelError(
            f"no such model file {str(path)!r}; built-in robots: {', '.join(ROBOTS)} "
            f"(regenerate the files with ocskills.robots.model_files.write_models())"
        )
    try:
        return path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ModelError(f"cannot read model file {str(path)!r}: {exc}") from exc


def validate_urdf_text(text: str) -> ET.Element:
    """Check that ``text`` is a URDF this package can load.

    Checks: well-formed XML; the root element is ``<robot>``; every ``<joint>`` has a
    ``<parent>`` and ``<child>`` naming existing links; every link moved by a non-fixed joint has
    an ``<inertial>`` with a positive ``<mass value=...>`` and non-negative ``ixx, iyy, izz``.

    Returns
    -------
    xml.etree.ElementTree.Element
        The parsed ``<robot>`` element.

    Raises
    ------
    ModelError
        Naming the first problem found.
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"malformed URDF XML: {exc}") from exc
    if root.tag != "robot":
        raise ModelError(f"URDF root element must be <robot>, got <{root.tag}>")
    links = {}
    for link in root.findall("link"):
        name = link.get("name")
        if not name:
            raise ModelError("URDF <link> without a name attribute")
        links[name] = link
    if not links:
        raise ModelError("URDF <robot> has no <link>")
    for joint in root.findall("joint"):
        jname = joint.get("name", "?")
        refs = {}
        for role in ("parent", "child"):
            elem = joint.find(role)
            ref = None if elem is None else elem.get("link")
            if ref is None:
                raise ModelError(f"URDF joint {jname!r} has no <{role} link=...>")
            if ref not in links:
                raise ModelError(
                    f"URDF joint {jname!r}: {role} link {ref!r} does not exist; "
                    f"links: {', '.join(links)}"
                )
            refs[role] = ref
        if joint.get("type", "fixed") == "fixed":
            continue
        child = links[refs["child"]]
        mass = child.find("inertial/mass")
        value = None if mass is None else mass.get("value")
        try:
            ok = value is not None and float(value) > 0.0
        except ValueError:
            ok = False
        if not ok:
            raise ModelError(
                f"URDF link {child.get('name')!r} (moved by joint {jname!r}) needs "
                f"<inertial><mass value=...> with a positive mass, got {value!r}"
            )
        inertia = child.find("inertial/inertia")
        for key in ("ixx", "iyy", "izz"):
            entry = None if inertia is None else inertia.get(key)
            try:
                ok = entry is not None and float(entry) >= 0.0
            except ValueError:
                ok = False
            if not ok:
                raise ModelError(
                    f"URDF link {child.get('name')!r}: <inertia {key}=...> must be a number "
                    f">= 0, got {entry!r}"
                )
    return root


def urdf_joint_efforts(text: str) -> dict[str, float]:
    """Effort (torque) limit [Nm] of every moving joint of a URDF, by joint name, in file order.

    Joints without a ``<limit effort=...>`` get 0 (passive).

    Raises
    ------
    ModelError
        If the text is not a valid URDF or an effort is not a number.
    """
    root = validate_urdf_text(text)
    out = {}
    for joint in root.findall("joint"):
        if joint.get("type", "fixed") == "fixed":
            continue
        limit = joint.find("limit")
        raw = "0" if limit is None else limit.get("effort", "0")
        try:
            out[joint.get("name", "")] = float(raw)
        except ValueError as exc:
            raise ModelError(
                f"URDF joint {joint.get('name')!r}: effort must be a number, got {raw!r}"
            ) from exc
    return out


def _num(value: float) -> str:
    return f"{value:.6g}"


def parameter_table(spec: PlanarChainSpec) -> str:
    """Markdown table of every parameter of a spec (used in ``models/README.md``).

    One row per link from the base outwards: joint, length [m], mass [kg], center of mass
    distance from the joint [m], inertia about the CoM [kg m^2], direction at ``q = 0``, joint
    range [rad] and torque limit [Nm]; a first line gives base height, axis and gravity.
    """
    head = (
        f"base height {_num(spec.base_height)} m, joint axis (0, {spec.axis:+d}, 0), "
        f"gravity {_num(spec.gravity)} m/s^2, total mass {_num(spec.total_mass)} kg\n\n"
        "| link | joint | length [m] | mass [kg] | com [m] | inertia [kg m^2] | points "
        "| range [rad] | torque limit [Nm] |\n"
        "|---|---|---|---|---|---|---|---|---|\n"
    )
    rows = []
    for link in spec.links:
        rng = (
            "continuous" if link.lower is None or link.upper is None
            else f"[{_num(link.lower)}, {_num(link.upper)}]"
        )
        effort = _num(link.effort) if link.actuated else "passive"
        rows.append(
            f"| {link.name} | {link.joint_name} | {_num(link.length)} | {_num(link.mass)} "
            f"| {_num(link.com)} | {_num(link.inertia)} | {'up' if link.direction > 0 else 'down'} "
            f"| {rng} | {effort} |"
        )
    return head + "\n".join(rows) + "\n"
