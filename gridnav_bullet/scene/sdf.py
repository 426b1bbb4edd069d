"""Gazebo worlds as scenes: the static models of an SDF world file (plain or gzipped) as upright
:class:`~gridnav_bullet.solids.Solid` primitives, for the pybullet world and the maps alike.

What is built: every ``<model>`` of the ``<world>`` that is static, each collision of each link whose
geometry is a ``<box>``, a ``<cylinder>`` or a ``<sphere>``. A collision's pose is composed the way Gazebo
composes it: world <- model <- link <- collision, each ``<pose>`` being ``x y z roll pitch yaw`` (m, rad;
rotation Rz(yaw) Ry(pitch) Rx(roll); ``degrees="true"`` and ``rotation_format="quat_xyzw"`` are read too).
A horizontal ``<plane>`` at z = 0 is the floor, which the simulator has already: it is skipped, and so is a
model (the ground plane) that holds nothing else.

The world's ``<state>`` (its first one, as Gazebo reads it) wins over the models' own poses, because Gazebo
loads the models and then applies that state: a model listed there is placed at the state's model pose, and
a link listed there with a ``<pose>`` at that pose in the world frame (Gazebo's link states are world
poses); models named in its ``<deletions>`` are left out and the models of its ``<insertions>`` are built.

A shape must stand upright: a cylinder's axis and one of a box's axes within :data:`TILT_TOLERANCE` of the
vertical (a box turned 90 degrees about x is upright; its footprint is then its y-z face). What the
loader cannot build (a tilted shape, a mesh or another geometry, an ``<include>``, an ``<actor>``, a
``<population>``, a nested model, a model that is not static, a pose relative to a named frame, a scaled
model state) is a :class:`~gridnav_bullet.errors.BadInput` naming the file and the model, or, with
``skip_unsupported``, the whole model is left out and listed in :attr:`SdfWorld.skipped`.

Parsing uses :mod:`xml.etree.ElementTree` after an expat pass that refuses any DOCTYPE and entity
declaration (no entity expansion, no external resources); a file larger than :data:`MAX_SDF_BYTES`
(after decompression) is refused.
"""

from __future__ import annotations

import functools
import gzip
import io
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from xml.parsers import expat

import numpy as np

from ..errors import BadInput
from ..solids import Solid

#: rad: how far a cylinder's axis (or a box's most vertical axis) may lean and still count as upright
TILT_TOLERANCE = 1e-3
#: bytes: the largest world file read (decompressed)
MAX_SDF_BYTES = 64_000_000
#: what to set to skip the models the loader cannot build
SKIP_HINT = "world.sdf_skip_unsupported: true skips such models"


@dataclass(frozen=True)
class SkippedModel:
    """A model the loader could not build: its name and why."""

    name: str
    reason: str

    def text(self) -> str:
        return f"{self.name}: {self.reason}"


@dataclass(frozen=True)
class SdfWorld:
    """What a world file gave: path, the solids (world frame), the names of the models built and the
    models skipped (only with skip_unsupported)."""

    path: str
    solids: tuple[Solid, ...]
    models: tuple[str, ...]
    skipped: tuple[SkippedModel, ...] = ()


class _Unsupported(Exception):
    """A model the loader cannot build (the message says why)."""


def load_sdf(path: str | Path, *, skip_unsupported: bool = False) -> SdfWorld:
    """The static world of an SDF file (plain or gzipped, told by its first bytes); BadInput naming the
    file (and the model) on anything the loader cannot read or build. Cached by path, size and mtime."""
    p = Path(path)
    try:
        st = p.stat()
    except OSError:
        raise BadInput(str(p), None, "world file does not exist") from None
    if not p.is_file():
        raise BadInput(str(p), None, "is not a file")
    return _load_cached(str(p.resolve()), st.st_mtime_ns, st.st_size, skip_unsupported, str(p))


@functools.lru_cache(maxsize=32)
def _load_cached(resolved: str, mtime_ns: int, size: int, skip: bool, shown: str) -> SdfWorld:
    return parse_sdf(_read(Path(resolved), shown), shown, skip_unsupported=skip)


def _read(path: Path, shown: str) -> bytes:
    try:
        with open(path, "rb") as f:
            head = f.read(2)
            f.seek(0)
            stream = gzip.GzipFile(fileobj=f) if head == b"\x1f\x8b" else f
            data = stream.read(MAX_SDF_BYTES + 1)
    except (OSError, EOFError, gzip.BadGzipFile) as exc:
        raise BadInput(shown, None, f"cannot read the world file ({exc})") from None
    if len(data) > MAX_SDF_BYTES:
        raise BadInput(shown, None, f"world file is larger than {MAX_SDF_BYTES / 1e6:.0f} MB")
    return data


def _refuse_declarations(data: bytes, source: str) -> None:
    """An expat pass that stops at a DOCTYPE or an entity declaration (BadInput) or at malformed XML."""

    class _Declared(Exception):
        pass

    def doctype(*_: object) -> None:
        raise _Declared("a DOCTYPE")

    def entity(*_: object) -> None:
        raise _Declared("an entity declaration")

    parser = expat.ParserCreate()
    parser.StartDoctypeDeclHandler = doctype
    parser.EntityDeclHandler = entity
    try:
        parser.Parse(data, True)
    except _Declared as exc:
        raise BadInput(source, None, f"holds {exc}; world files with DTDs or entities are refused") from None
    except expat.ExpatError as exc:
        raise BadInput(source, None, f"not well-formed XML ({exc})") from None


def parse_sdf(data: bytes | str, source: str = "<sdf>", *, skip_unsupported: bool = False) -> SdfWorld:
    """The static world of SDF text (see the module's docstring); ``source`` names it in errors."""
    raw = data.encode("utf-8") if isinstance(data, str) else data
    _refuse_declarations(raw, source)
    root = ET.parse(io.BytesIO(raw)).getroot()
    if root.tag != "sdf":
        raise BadInput(source, None, f"the root element is <{root.tag}>, not <sdf>")
    worlds = root.findall("world")
    if len(worlds) != 1:
        raise BadInput(source, None, f"holds {len(worlds)} <world> elements; the loader reads one")
    world = worlds[0]
    state = world.find("state")
    state_models = {m.get("name", ""): m for m in state.findall("model")} if state is not None else {}
    deleted = (
        {(n.text or "").strip() for n in state.findall("deletions/name")} if state is not None else set()
    )
    inserted = state.findall("insertions/model") if state is not None else []

    solids: list[Solid] = []
    built: list[str] = []
    skipped: list[SkippedModel] = []
    for i, elem in enumerate([*world, *inserted]):
        if elem.tag not in ("model", "include", "actor", "population"):
            continue  # lights, physics, the GUI's camera, plugins, ...: nothing solid
        name = _element_name(elem, i)
        if elem.tag == "model" and name in deleted:
            continue
        try:
            if elem.tag != "model":
                raise _Unsupported(f"an <{elem.tag}> (only models written out in the file are built)")
            got = _model_solids(elem, name, state_models.get(name), source)
        except _Unsupported as exc:
            if not skip_unsupported:
                raise BadInput(source, f"model {name!r}", f"{exc}; {SKIP_HINT}") from None
            skipped.append(SkippedModel(name, str(exc)))
            continue
        if got is not None:
            solids += got
            built.append(name)
    return SdfWorld(source, tuple(solids), tuple(built), tuple(skipped))


def _element_name(elem: ET.Element, index: int) -> str:
    name = elem.get("name") or (elem.findtext("name") or "").strip() or (elem.findtext("uri") or "").strip()
    return name or f"<{elem.tag} #{index}>"


def _model_solids(model: ET.Element, name: str, state: ET.Element | None, source: str) -> list[Solid] | None:
    """The model's solids; None for a model that is only the floor. _Unsupported when it cannot be built."""
    where = f"model {name!r}"
    if not _flag(model.findtext("static"), source, where):
        raise _Unsupported("not static (the loader builds static models only)")
    for tag in ("model", "include"):
        if model.find(tag) is not None:
            raise _Unsupported(f"holds a nested <{tag}>")
    pose = _pose(model.find("pose"), source, where)
    link_states: dict[str, ET.Element] = {}
    if state is not None:
        scale = state.findtext("scale")
        if scale is not None and not np.allclose(_numbers(scale, 3, source, where), 1.0):
            raise _Unsupported(f"its <state> scales it by {scale.strip()}")
        if state.find("pose") is not None:
            pose = _pose(state.find("pose"), source, where)
        link_states = {ls.get("name", ""): ls for ls in state.findall("link")}
    solids: list[Solid] = []
    floor_only = True
    for link in model.findall("link"):
        lname = link.get("name", "")
        ls = link_states.get(lname)
        if ls is not None and ls.find("pose") is not None:
            link_pose = _pose(ls.find("pose"), source, where)  # a link state's pose is in the world frame
        else:
            link_pose = pose @ _pose(link.find("pose"), source, where)
        for col in link.findall("collision"):
            cname = f"{name}::{lname}::{col.get('name', '')}"
            solid = _collision_solid(col, link_pose @ _pose(col.find("pose"), source, where), cname, source)
            if solid is not None:
                solids.append(solid)
                floor_only = False
    if floor_only and model.findall("link/collision"):
        return None
    return solids


def _collision_solid(col: ET.Element, T: np.ndarray, name: str, source: str) -> Solid | None:
    """One collision as a Solid (None for the floor plane)."""
    geom = col.find("geometry")
    shapes = list(geom) if geom is not None else []
    if len(shapes) != 1:
        raise _Unsupported(f"collision {name!r} has {len(shapes)} geometries (one is needed)")
    g = shapes[0]
    where = f"collision {name!r}"
    R, centre = T[:3, :3], tuple(float(v) for v in T[:3, 3])
    if g.tag == "plane":
        normal = R @ _numbers(g.findtext("normal") or "0 0 1", 3, source, where)
        if _tilt(normal) <= TILT_TOLERANCE and abs(centre[2]) <= 1e-6:
            return None
        raise _Unsupported(f"{where} is a plane that is not the floor (horizontal at z = 0)")
    if g.tag == "sphere":
        r = _positive(g.findtext("radius") or "0.5", source, f"{where} radius")
        return Solid("sphere", centre, (r, r, r), 0.0, name)
    if g.tag == "cylinder":
        r = _positive(g.findtext("radius") or "0.5", source, f"{where} radius")
        length = _positive(g.findtext("length") or "1", source, f"{where} length")
        tilt = _tilt(R[:, 2])
        if tilt > TILT_TOLERANCE:
            raise _Unsupported(f"{where}: the cylinder leans {math.degrees(tilt):.3g} degrees from upright")
        return Solid("cylinder", centre, (r, r, length / 2.0), 0.0, name)
    if g.tag == "box":
        size = _numbers(g.findtext("size") or "1 1 1", 3, source, f"{where} size")
        if not np.all(size > 0):
            raise BadInput(source, f"{where} size", f"must be positive, got {list(size)}")
        k = int(np.argmax(np.abs(R[2, :])))  # the box's axis nearest the vertical
        tilt = _tilt(R[:, k])
        if tilt > TILT_TOLERANCE:
            raise _Unsupported(f"{where}: the box leans {math.degrees(tilt):.3g} degrees from upright")
        i, j = (a for a in range(3) if a != k)
        yaw = math.atan2(R[1, i], R[0, i])
        return Solid("box", centre, (size[i] / 2.0, size[j] / 2.0, size[k] / 2.0), yaw, name)
    raise _Unsupported(f"{where} is a <{g.tag}> (the loader builds box, cylinder and sphere)")


def _tilt(axis: np.ndarray) -> float:
    """rad between a direction (either sense) and the vertical."""
    n = float(np.linalg.norm(axis))
    return math.acos(min(1.0, abs(float(axis[2])) / n)) if n > 0 else math.pi / 2


def _flag(text: str | None, source: str, where: str) -> bool:
    v = (text or "false").strip().lower()
    if v in ("1", "true"):
        return True
    if v in ("0", "false"):
        return False
    raise BadInput(source, f"{where} static", f"expected true/false or 1/0, got {text!r}")


def _numbers(text: str, n: int, source: str, where: str) -> np.ndarray:
    try:
        vals = [float(p) for p in text.split()]
    except ValueError:
        raise BadInput(source, where, f"expected {n} numbers, got {text.strip()!r}") from None
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise BadInput(source, where, f"expected {n} finite numbers, got {text.strip()!r}")
    return np.array(vals)


def _positive(text: str, source: str, where: str) -> float:
    v = float(_numbers(text, 1, source, where)[0])
    if v <= 0:
        raise BadInput(source, where, f"must be positive, got {v:g}")
    return v


def _pose(elem: ET.Element | None, source: str, where: str) -> np.ndarray:
    """The 4x4 transform of a <pose> (identity for None or empty)."""
    T = np.eye(4)
    if elem is None or not (elem.text or "").strip():
        return T
    for attr in ("frame", "relative_to"):
        if elem.get(attr):
            raise _Unsupported(f"a pose relative to the frame {elem.get(attr)!r}")
    fmt = elem.get("rotation_format", "euler_rpy")
    if fmt == "quat_xyzw":
        v = _numbers(elem.text or "", 7, source, f"{where} pose")
        T[:3, :3] = _quat_matrix(v[3:])
        T[:3, 3] = v[:3]
        return T
    if fmt != "euler_rpy":
        raise BadInput(source, f"{where} pose", f"unknown rotation_format {fmt!r}")
    v = _numbers(elem.text or "", 6, source, f"{where} pose")
    if (elem.get("degrees") or "").strip().lower() in ("true", "1"):
        v[3:] = np.radians(v[3:])
    if v[3] or v[4] or v[5]:
        T[:3, :3] = rpy_matrix(*v[3:])
    T[:3, 3] = v[:3]
    return T


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """SDF's rotation of ``roll pitch yaw`` (rad): Rz(yaw) @ Ry(pitch) @ Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(q))
    if n == 0.0:
        raise _Unsupported("a pose with a zero quaternion")
    x, y, z, w = q / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
