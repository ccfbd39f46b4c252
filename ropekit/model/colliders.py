"""Colliders: rigid obstacles the rods may touch but never pass through, and contact settings.

Every collider becomes a triangle surface for the contact solver (contact.py): planes a large
square around the scene, spheres and capsules subdivided icospheres and capsules, boxes their 12
triangles, meshes as read (OBJ, STL, PLY through trimesh). A collider may move rigidly with the
same keyframed motion as a support (motion.Keyframes: positions of its reference point and
rotations about it), or spin about an axis through that point like a spinning support
(motion.Spin). Global coordinates [m] throughout.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from ..errors import ModelError
from .motion import Keyframes, Spin


def _vec(value, what: str, nonzero: bool = False) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ModelError(f"{what} must be three finite numbers, got {value!r}")
    if nonzero and np.linalg.norm(v) < 1e-12:
        raise ModelError(f"{what} must be a non-zero vector, got {value!r}")
    return v


def _positive(value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value <= 0:
        raise ModelError(f"{what} must be a positive number, got {value!r}")
    return float(value)


def _friction(value) -> float:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value < 0:
        raise ModelError(f"friction must be a non-negative number, got {value!r}")
    return float(value)


@dataclass(frozen=True, eq=False)
class Collider:
    """Base: `friction` (Coulomb coefficient; None: the contact settings' default) and an
    optional rigid `motion` about `origin` (the point its keyframe positions move and its
    rotations turn about): Keyframes, or a Spin about an axis through `origin`."""

    friction: float | None = field(default=None, kw_only=True)
    motion: Keyframes | Spin | None = field(default=None, kw_only=True)
    name: str = field(default="", kw_only=True)

    def __post_init__(self) -> None:
        object.__setattr__(self, "friction", _friction(self.friction))
        if self.motion is not None and not isinstance(self.motion, (Keyframes, Spin)):
            raise ModelError("a collider's motion must be keyframes or a spin")

    @property
    def origin(self) -> np.ndarray:
        """The point that the keyframe positions move (and rotations turn about)."""
        return np.zeros(3)

    def surface(self, scene_size: float) -> tuple[np.ndarray, np.ndarray]:
        """Triangles of the collider at rest: vertices (n, 3) [m] and faces (m, 3)."""
        raise NotImplementedError

    def placed(self, vertices: np.ndarray, t: float) -> np.ndarray:
        """The rest `vertices` moved by the collider's motion at time t [s]."""
        if self.motion is None:
            return vertices
        o = self.origin
        turned = (vertices - o) @ self.motion.matrix(t).T
        return self.motion.position(t, o) + turned


@dataclass(frozen=True, eq=False)
class Plane(Collider):
    """The half space below `point` along `normal` is solid (a floor with normal up)."""

    point: np.ndarray = field(default_factory=lambda: np.zeros(3))
    normal: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "point", _vec(self.point, "plane point"))
        n = _vec(self.normal, "plane normal", nonzero=True)
        object.__setattr__(self, "normal", n / np.linalg.norm(n))

    @property
    def origin(self) -> np.ndarray:
        return self.point

    def surface(self, scene_size: float) -> tuple[np.ndarray, np.ndarray]:
        """A square of side 100 scene sizes around `point` (contact solvers take triangles)."""
        n = self.normal
        u = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        u /= np.linalg.norm(u)
        w = np.cross(n, u)
        h = 50.0 * scene_size
        corners = self.point + h * np.array([-u - w, u - w, u + w, -u + w])
        return corners, np.array([[0, 1, 2], [0, 2, 3]])


@dataclass(frozen=True, eq=False)
class Sphere(Collider):
    center: np.ndarray = field(default_factory=lambda: np.zeros(3))
    radius: float = 1.0

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "center", _vec(self.center, "sphere center"))
        object.__setattr__(self, "radius", _positive(self.radius, "sphere radius"))

    @property
    def origin(self) -> np.ndarray:
        return self.center

    def surface(self, scene_size: float) -> tuple[np.ndarray, np.ndarray]:
        """An icosphere of 1280 triangles: its vertices on the sphere, its faces at most 0.45%
        of R inside it."""
        import trimesh

        m = trimesh.creation.icosphere(subdivisions=3, radius=self.radius)
        return np.asarray(m.vertices) + self.center, np.asarray(m.faces)


@dataclass(frozen=True, eq=False)
class Capsule(Collider):
    """The points within `radius` of the segment from `a` to `b`."""

    a: np.ndarray = field(default_factory=lambda: np.zeros(3))
    b: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    radius: float = 0.1

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "a", _vec(self.a, "capsule a"))
        object.__setattr__(self, "b", _vec(self.b, "capsule b"))
        object.__setattr__(self, "radius", _positive(self.radius, "capsule radius"))
        if np.linalg.norm(self.b - self.a) < 1e-12:
            raise ModelError("capsule a and b coincide: use a sphere")

    @property
    def origin(self) -> np.ndarray:
        return 0.5 * (self.a + self.b)

    def surface(self, scene_size: float) -> tuple[np.ndarray, np.ndarray]:
        import trimesh

        axis = self.b - self.a
        height = float(np.linalg.norm(axis))
        m = trimesh.creation.capsule(height=height, radius=self.radius, count=[48, 48])
        # trimesh's capsule runs along z from 0 to height: turn z onto the axis
        z = axis / height
        x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        frame = np.array([x, np.cross(z, x), z])
        v = np.asarray(m.vertices)
        v = v - [0.0, 0.0, v[:, 2].min() + self.radius]
        return self.a + v @ frame, np.asarray(m.faces)


@dataclass(frozen=True, eq=False)
class Box(Collider):
    """A box of edge lengths `size` centred at `center`, turned by the quaternion `rotation`
    [w, x, y, z]."""

    center: np.ndarray = field(default_factory=lambda: np.zeros(3))
    size: np.ndarray = field(default_factory=lambda: np.ones(3))
    rotation: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "center", _vec(self.center, "box center"))
        size = _vec(self.size, "box size")
        if np.any(size <= 0):
            raise ModelError(f"box size must be three positive lengths, got {self.size!r}")
        object.__setattr__(self, "size", size)
        q = np.asarray(self.rotation, dtype=float)
        if q.shape != (4,) or not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-12:
            raise ModelError(f"box rotation must be a non-zero quaternion [w, x, y, z], got {self.rotation!r}")
        object.__setattr__(self, "rotation", q / np.linalg.norm(q))

    @property
    def origin(self) -> np.ndarray:
        return self.center

    def surface(self, scene_size: float) -> tuple[np.ndarray, np.ndarray]:
        import trimesh
        from scipy.spatial.transform import Rotation

        m = trimesh.creation.box(extents=self.size)
        turn = Rotation.from_quat(self.rotation[[1, 2, 3, 0]]).as_matrix()
        return self.center + np.asarray(m.vertices) @ turn.T, np.asarray(m.faces)


@dataclass(frozen=True, eq=False)
class MeshCollider(Collider):
    """A closed or open triangle surface: `vertices` (n, 3) [m] and `faces` (m, 3)."""

    vertices: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    faces: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), dtype=int))

    def __post_init__(self) -> None:
        super().__post_init__()
        v = np.asarray(self.vertices, dtype=float)
        f = np.asarray(self.faces)
        if v.ndim != 2 or v.shape[1] != 3 or len(v) < 3 or not np.all(np.isfinite(v)):
            raise ModelError("a mesh collider needs at least three finite vertices [x, y, z]")
        if f.ndim != 2 or f.shape[1] != 3 or len(f) == 0 or not np.issubdtype(f.dtype, np.integer) \
                or f.min() < 0 or f.max() >= len(v):
            raise ModelError("a mesh collider needs triangles indexing its vertices")
        area = np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
        if np.any(area <= 1e-14 * max(1.0, np.ptp(v) ** 2)):
            raise ModelError(f"a mesh collider has {int(np.sum(area <= 1e-14 * max(1.0, np.ptp(v) ** 2)))} "
                             "degenerate (zero-area) triangles")
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "faces", f.astype(int))

    @property
    def origin(self) -> np.ndarray:
        return self.vertices.mean(axis=0)

    def surface(self, scene_size: float) -> tuple[np.ndarray, np.ndarray]:
        return self.vertices, self.faces

    @classmethod
    def from_file(cls, path: str | os.PathLike, scale: float = 1.0, translation=(0.0, 0.0, 0.0),
                  rotation=(1.0, 0.0, 0.0, 0.0), **kwargs) -> MeshCollider:
        """Read an OBJ, STL or PLY file with trimesh (scaled, then rotated [w, x, y, z], then
        translated)."""
        import trimesh
        from scipy.spatial.transform import Rotation

        try:
            loaded = trimesh.load(os.fspath(path), force="mesh", process=False)
        except Exception as exc:  # trimesh raises many types for unreadable files
            raise ModelError(f"cannot read mesh {os.fspath(path)!r}: {exc}") from exc
        if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
            raise ModelError(f"mesh {os.fspath(path)!r} has no triangles")
        q = np.asarray(rotation, dtype=float)
        turn = Rotation.from_quat(q[[1, 2, 3, 0]] / np.linalg.norm(q)).as_matrix()
        v = _positive(scale, "mesh scale") * np.asarray(loaded.vertices) @ turn.T + _vec(translation, "translation")
        return cls(vertices=v, faces=np.asarray(loaded.faces), **kwargs)


@dataclass(frozen=True)
class ContactSettings:
    """How contact is resolved (contact.py). `friction`: the default Coulomb coefficient of every
    pair; `thickness` [m]: the contact radius of every rod (default: each rod's own, the
    section's half extent); `dhat` [m]: the barrier's activation gap (default 1% of the
    thickness); `stiffness`: the barrier stiffness (default: from the loads, see contact.py);
    `segments`: straight sub-segments per element for the contact geometry; `slip_speed`
    [m/s]: below it friction is a stiff viscous drag instead of Coulomb's constant force (the
    smoothing of IPC's friction: sticking contacts creep at most about this fast)."""

    friction: float = 0.0
    thickness: float | None = None
    dhat: float | None = None
    stiffness: float | None = None
    segments: int = 4
    slip_speed: float = 1e-3

    def __post_init__(self) -> None:
        object.__setattr__(self, "friction", _friction(self.friction) or 0.0)
        for key in ("thickness", "dhat", "stiffness", "slip_speed"):
            if getattr(self, key) is not None:
                _positive(getattr(self, key), f"contact {key}")
        if not isinstance(self.segments, int) or isinstance(self.segments, bool) or not 1 <= self.segments <= 64:
            raise ModelError(f"contact segments must be an integer in [1, 64], got {self.segments!r}")


def display_meshes(model, planes: bool = True) -> dict:
    """The model's colliders as triangle meshes to draw or bake (name -> trimesh.Trimesh, in
    the order given; unnamed ones are "<kind>_<index>"), where they are at rest (t = 0 of their
    motion: see display_motions). Planes become a square three times the size of the rods'
    reference shapes and the other colliders, centred under them; `planes=False` leaves them out
    (a preview draws its own ground grid)."""
    import trimesh

    return {name: trimesh.Trimesh(collider.placed(vertices, 0.0), faces, process=False)
            for name, collider, vertices, faces in _displayed(model, planes)}


def display_motions(model, planes: bool = True) -> dict:
    """The moving colliders of display_meshes: name -> a function of time t [s] giving the
    mesh's vertices (V, 3) [m] at t."""
    return {name: (lambda t, c=collider, v=vertices: c.placed(v, t))
            for name, collider, vertices, _ in _displayed(model, planes) if collider.motion is not None}


def _displayed(model, planes: bool):
    """(name, collider, rest vertices, faces) of every collider drawn."""
    if not model.colliders:
        return
    solids = [c.surface(1.0)[0] for c in model.colliders if not isinstance(c, Plane)]
    from .curves import evaluate_centerlines  # with numba, on use

    rods = evaluate_centerlines([r.centerline for r in model.rods], [r.node_s for r in model.rods])
    points = np.vstack([p.positions for p in rods] + solids)
    lower, upper = points.min(axis=0), points.max(axis=0)
    size = float(np.max(upper - lower)) or 1.0
    for index, collider in enumerate(model.colliders):
        if isinstance(collider, Plane):
            if not planes:
                continue
            centre = 0.5 * (lower + upper)
            point = centre - np.dot(centre - collider.point, collider.normal) * collider.normal
            # Plane.surface is a square of side 100 scene sizes: 3 sizes across
            vertices, faces = Plane(point=point, normal=collider.normal).surface(0.03 * size)
        else:
            vertices, faces = collider.surface(size)
        yield collider.name or f"{type(collider).__name__.lower()}_{index}", collider, vertices, faces
