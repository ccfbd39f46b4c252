"""Grooms: many short, thin strands (hair, fur) rooted on a surface that may move rigidly or
deform (a point cache).

Each strand is an ordinary Rod (its rest shape, so its initial curvatures, from the strand's
points) clamped at its root: the clamp holds the root point and the strand's root tangent and
rides on the root surface's rigid motion (motion.Riding), or follows its triangle of a point
cache (per-root Keyframes). Strands that do not touch each other are independent; the solvers
treat the groom's rods as one block-diagonal system.

A groom can also carry render strands: roots scattered over the surface, each following a blend
of its three nearest simulated (guide) strands with barycentric weights, so that many render
strands follow few simulated ones (levels of detail).

Lengths in metres, global coordinates, Z up, as everywhere in the model.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..errors import ModelError
from .centerline import Centerline, Curve, Line
from .material import Material
from .model import Clamp
from .motion import Keyframes, Riding, Spin
from .rod import Rod
from .section import circle

KERATIN = Material.from_moduli(3.0e9, poisson_ratio=0.35, density=1300.0, name="keratin")
"""Hair's default material: E about 3 GPa (Robbins, Chemical and Physical Behavior of Human Hair,
ch. 9: 3-4 GPa wet to dry), density 1300 kg/m^3."""

DEFAULT_WIDTH = 80e-6
"""A human hair's diameter, about 80 micrometres [m]."""


@dataclass(frozen=True, eq=False)
class RootSurface:
    """The surface strands grow from: a triangle mesh at rest (vertices (n, 3) [m], faces (m, 3))
    that either moves rigidly (`motion` about `origin`, default the vertices' centroid) or
    deforms (`animation`: times (T,) [s] and vertices (T, n, 3), a point cache, linear between
    its samples; `vertices` is its first)."""

    vertices: np.ndarray
    faces: np.ndarray
    motion: Spin | Keyframes | None = None
    origin: np.ndarray | None = None
    animation: tuple[np.ndarray, np.ndarray] | None = None

    def __post_init__(self) -> None:
        if self.animation is not None:
            if self.motion is not None:
                raise ModelError("a point-cached root surface moves by its cache: give it no motion")
            times, frames = (np.asarray(a, dtype=float) for a in self.animation)
            if (times.ndim != 1 or len(times) < 2 or np.any(np.diff(times) <= 0) or frames.ndim != 3
                    or frames.shape[0] != len(times) or frames.shape[2] != 3 or not np.all(np.isfinite(frames))):
                raise ModelError("a root surface's point cache needs increasing times and finite vertices per time")
            object.__setattr__(self, "animation", (times, frames))
            object.__setattr__(self, "vertices", frames[0])
        self._check()

    def _check(self) -> None:
        v = np.asarray(self.vertices, dtype=float)
        f = np.asarray(self.faces, dtype=np.int64)
        if v.ndim != 2 or v.shape[1] != 3 or len(v) < 3 or not np.all(np.isfinite(v)):
            raise ModelError("a root surface needs at least 3 finite vertices")
        if f.ndim != 2 or f.shape[1] != 3 or len(f) == 0 or f.min() < 0 or f.max() >= len(v):
            raise ModelError("a root surface needs triangles indexing its vertices")
        area = 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
        if area.sum() <= 0:
            raise ModelError("the root surface has no area")
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "faces", f)
        origin = v.mean(axis=0) if self.origin is None else np.asarray(self.origin, dtype=float)
        object.__setattr__(self, "origin", origin)

    def mesh(self):
        import trimesh

        return trimesh.Trimesh(self.vertices, self.faces, process=False)

    def root_motions(self, roots: np.ndarray) -> list:
        """The motion of each rest point of `roots` (k, 3) fixed to the surface, for its clamp:
        None (a still surface), one shared Riding (a rigid motion), or per point the Keyframes
        of its triangle (position by barycentric weights, rotation of the triangle's frame) at
        the point cache's times."""
        if self.animation is None:
            riding = None if self.motion is None else Riding(self.motion, self.origin)
            return [riding] * len(roots)
        times, frames = self.animation
        faces, bary = self._attachment(np.asarray(roots, dtype=float))
        corners = frames[:, self.faces[faces]]  # (T, k, 3, 3)
        positions = np.einsum("kj,tkjc->tkc", bary, corners)
        axes = _triangle_frames(corners)  # (T, k, 3, 3) rows
        turns = np.einsum("tkji,kjl->tkil", axes, axes[0])  # F_t^T F_0: rest vectors to time t
        from scipy.spatial.transform import Rotation

        motions = []
        for i in range(len(roots)):
            wxyz = Rotation.from_matrix(turns[:, i]).as_quat()[:, [3, 0, 1, 2]]
            motions.append(Keyframes(times, positions[:, i], wxyz))
        return motions

    def vertices_at(self, t: float) -> np.ndarray:
        """The surface's vertices (n, 3) at t [s]."""
        return self.placed(self.vertices, t) if self.animation is None else self._cache_at(t)

    def placed(self, points: np.ndarray, t: float) -> np.ndarray:
        """Rest `points` (k, 3) fixed to the surface, where the surface has carried them at t [s]."""
        points = np.asarray(points, dtype=float)
        if self.animation is not None:
            faces, bary = self._attachment(points)
            return np.einsum("kj,kjc->kc", bary, self._cache_at(t)[self.faces[faces]])
        if self.motion is None:
            return points
        return self.motion.position(t, self.origin) + (points - self.origin) @ self.motion.matrix(t).T

    def _cache_at(self, t: float) -> np.ndarray:
        times, frames = self.animation
        t = float(np.clip(t, times[0], times[-1]))
        k = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2))
        u = (t - times[k]) / (times[k + 1] - times[k])
        return (1.0 - u) * frames[k] + u * frames[k + 1]

    def _attachment(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Triangles and barycentric weights of rest points on the surface, kept per point set
        (a bake asks for the same roots every frame)."""
        import trimesh

        key = points.tobytes()
        cache = self.__dict__.setdefault("_attachments", {})
        if key not in cache:
            closest, faces, _ = attach(self, points)
            bary = trimesh.triangles.points_to_barycentric(self.vertices[self.faces[faces]], closest)
            cache[key] = (faces, bary)
        return cache[key]


def _triangle_frames(corners: np.ndarray) -> np.ndarray:
    """Orthonormal frames (..., 3, 3), rows (first edge, normal x edge, normal), of triangles
    with corners (..., 3, 3)."""
    e1 = corners[..., 1, :] - corners[..., 0, :]
    n = np.cross(e1, corners[..., 2, :] - corners[..., 0, :])
    e1 = e1 / np.linalg.norm(e1, axis=-1, keepdims=True)
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    return np.stack([e1, np.cross(n, e1), n], axis=-2)


def attach(surface: RootSurface, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Follicles of `points` (k, 3): the closest surface points, their triangles, and the unit
    surface normals there (vertex normals blended barycentrically)."""
    import trimesh
    from scipy.spatial import cKDTree

    mesh = surface.mesh()
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    # the closest triangle is nearly always among the 16 with the nearest centroids (a mesh of
    # very uneven triangles could need more); exact distances decide among them
    k = min(16, len(mesh.faces))
    _, near = cKDTree(mesh.triangles_center).query(points, k=k)
    near = near.reshape(len(points), k)
    candidates = trimesh.triangles.closest_point(mesh.triangles[near.ravel()], np.repeat(points, k, axis=0))
    distance = np.linalg.norm(candidates.reshape(len(points), k, 3) - points[:, None, :], axis=2)
    best = np.argmin(distance, axis=1)
    faces = near[np.arange(len(points)), best]
    closest = candidates.reshape(len(points), k, 3)[np.arange(len(points)), best]
    bary = trimesh.triangles.points_to_barycentric(mesh.triangles[faces], closest)
    normals = np.einsum("kj,kjc->kc", bary, mesh.vertex_normals[mesh.faces[faces]])
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.where(length > 1e-12, normals / np.maximum(length, 1e-300), mesh.face_normals[faces])
    return closest, faces, normals


@dataclass(frozen=True)
class Generate:
    """Strands grown along the surface normal: `count` roots scattered uniformly by area,
    lengths `length` (1 +- `length_spread` uniformly) [m], curled as a helix of `curl_radius` [m]
    and `curl_turns` turns about the normal (random phase), all drawn from `seed`."""

    count: int
    length: float
    length_spread: float = 0.0
    curl_radius: float = 0.0
    curl_turns: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        if isinstance(self.count, bool) or not isinstance(self.count, int) or self.count < 1:
            raise ModelError(f"a groom needs at least 1 strand, got count = {self.count!r}")
        if not (np.isfinite(self.length) and self.length > 0):
            raise ModelError(f"strand length must be positive, got {self.length!r}")
        if not 0.0 <= self.length_spread < 1.0:
            raise ModelError(f"length_spread must be in [0, 1), got {self.length_spread!r}")
        if self.curl_radius < 0 or self.curl_turns < 0:
            raise ModelError("curl_radius and curl_turns must be at least 0")
        shortest = self.length * (1.0 - self.length_spread)
        if 2.0 * np.pi * self.curl_radius * self.curl_turns >= 0.9 * shortest:
            raise ModelError(f"the curl ({self.curl_turns:g} turns of radius {self.curl_radius:g} m) is too tight "
                             f"for strands of {shortest:g} m: the curl's circumference must stay below 90% of a strand")


def generate(surface: RootSurface, spec: Generate, points_per_strand: int = 16) -> list[np.ndarray]:
    """The rest shapes of generated strands, (points_per_strand, 3) each, root first."""
    import trimesh

    rng = np.random.default_rng(spec.seed)
    roots, _ = trimesh.sample.sample_surface(surface.mesh(), spec.count, seed=rng)
    roots, _, normals = attach(surface, roots)
    lengths = spec.length * (1.0 + spec.length_spread * rng.uniform(-1.0, 1.0, spec.count))
    phases = rng.uniform(0.0, 2.0 * np.pi, spec.count)
    u = np.linspace(0.0, 1.0, points_per_strand)
    strands = []
    for root, n, length, phase in zip(roots, normals, lengths, phases):
        e1, e2 = _tangents(n)
        angle = 2.0 * np.pi * spec.curl_turns * u
        coil = spec.curl_radius * 2.0 * np.pi * spec.curl_turns
        rise = np.sqrt(length**2 - coil**2)  # the helix's arc length is the strand's length
        c, s = np.cos(angle + phase) - np.cos(phase), np.sin(angle + phase) - np.sin(phase)
        strands.append(root + np.outer(rise * u, n) + spec.curl_radius * (np.outer(c, e1) + np.outer(s, e2)))
    return strands


def _tangents(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors completing the unit `n` to a right-handed basis."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = _cross(n, helper)
    e1 /= np.linalg.norm(e1)
    return e1, _cross(n, e1)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of two 3-vectors: np.cross's products and differences, without its overhead
    (50 us a call; called for every strand)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def up_for(points: np.ndarray) -> np.ndarray:
    """A direction far from every tangent of the polyline (the section axis iz is `up` made
    normal to the tangent, so it must never be parallel to it)."""
    t = np.diff(points, axis=0)
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-300)
    candidates = np.vstack([np.eye(3), _tangents(t[0] / np.linalg.norm(t[0]))])
    worst = np.abs(t @ candidates.T).max(axis=0)
    return candidates[int(np.argmin(worst))]


@dataclass(frozen=True, eq=False)
class RenderStrands:
    """Render strands: rest roots (R, 3) on the surface and, per root, its three guides (indices
    into the groom's strands) with barycentric weights (non-negative, summing to 1)."""

    roots: np.ndarray
    guides: np.ndarray
    weights: np.ndarray


@dataclass(frozen=True, eq=False)
class Groom:
    """What a model keeps of a groom beyond its rods: the strands' rod names (in curve order),
    their widths [m], the root surface, and the render strands (or None)."""

    name: str
    rods: tuple[str, ...]
    widths: np.ndarray
    surface: RootSurface
    render: RenderStrands | None = field(default=None)


STRETCH_SCALE = 0.01
"""A strand's default Rod.stretch_scale: a 100 micrometre strand of 10 cm is 1000 diameters
long, where the element's membrane locking is worst. Scaled, its 12-element shape error drops
about 25-fold, Newton needs fewer iterations, and it stretches by 4e-5 under its own weight
instead of 4e-7 (tests/verification/test_grooms.py)."""


def groom_rods(name: str, strands: list[np.ndarray | Centerline], widths, surface: RootSurface, elements: int,
               material: Material = KERATIN,
               stretch_scale: float = STRETCH_SCALE) -> tuple[list[Rod], list[Clamp], np.ndarray]:
    """One Rod per strand (named NAME_0000, ...; a circle of the strand's width; its rest shape
    the strand's centerline, see strand_centerline) and the Clamp of each root, riding on the
    surface's motion.
    Returns the rods, the clamps and the widths (one per strand)."""
    if not strands:
        raise ModelError("a groom needs at least one strand")
    widths = np.broadcast_to(np.asarray(widths, dtype=float), (len(strands),)).copy()
    if not np.all(np.isfinite(widths)) or np.any(widths <= 0):
        raise ModelError("strand widths must be positive")
    from .curves import evaluate_centerlines  # with numba, on use

    centerlines = strand_centerlines(strands)
    roots = np.array([p.positions[0] for p in evaluate_centerlines(centerlines, [np.zeros(1)] * len(centerlines))])
    rods, clamps = [], []
    for i, (centerline, width, motion) in enumerate(zip(centerlines, widths, surface.root_motions(roots))):
        rod_name = f"{name}_{i:04d}"
        rods.append(Rod(rod_name, centerline, circle(float(width)), material, elements, stretch_scale=stretch_scale))
        clamps.append(Clamp(rod_name, "start", motion=motion))
    return rods, clamps, widths


def strand_centerlines(strands: list[np.ndarray | Centerline]) -> list[Centerline]:
    """strand_centerline of every strand, the curves through points built together (Curve.through)."""
    shapes = [_strand_shape(strand, i) for i, strand in enumerate(strands)]
    bent = [i for i, shape in enumerate(shapes) if isinstance(shape, tuple)]
    for i, curve in zip(bent, Curve.through([shapes[i][0] for i in bent], [shapes[i][1] for i in bent])):
        shapes[i] = curve
    return shapes


def strand_centerline(strand: np.ndarray | Centerline, index: int = 0) -> Centerline:
    """A strand's rest centerline: a Centerline as given, or the smooth curve through points
    (k, 3), root first (a Line when they are collinear)."""
    shape = _strand_shape(strand, index)
    return Curve(*shape) if isinstance(shape, tuple) else shape


def _strand_shape(strand: np.ndarray | Centerline, index: int) -> Centerline | tuple[np.ndarray, np.ndarray]:
    """A strand's Centerline as given, its Line when its points are collinear, or else its
    checked points and the `up` of the Curve through them."""
    if isinstance(strand, Centerline):
        return strand
    points = np.asarray(strand, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 2 or not np.all(np.isfinite(points)):
        raise ModelError(f"strand {index} needs at least 2 finite points [x, y, z]")
    if np.any(np.linalg.norm(np.diff(points, axis=0), axis=1) < 1e-12):
        raise ModelError(f"strand {index} has repeated points")
    up = up_for(points)
    if len(points) == 2 or _straight(points):
        return Line(points[0], points[-1], up=up)
    return points, up


def _straight(points: np.ndarray) -> bool:
    chord = points[-1] - points[0]
    off = np.cross(points - points[0], chord / np.linalg.norm(chord))
    return bool(np.max(np.linalg.norm(off, axis=1)) < 1e-9 * np.linalg.norm(chord))


def render_strands(surface: RootSurface, guide_roots: np.ndarray, count: int, seed: int = 1) -> RenderStrands:
    """`count` render roots scattered over the surface by area (from `seed`), each with the three
    nearest guide roots and its barycentric weights in their triangle (projected; clipped to the
    triangle, so every weight is in [0, 1])."""
    import trimesh
    from scipy.spatial import cKDTree

    guide_roots = np.asarray(guide_roots, dtype=float)
    if len(guide_roots) < 3:
        raise ModelError(f"render strands blend three guides; the groom has {len(guide_roots)}")
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ModelError(f"render strand count must be at least 1, got {count!r}")
    roots, _ = trimesh.sample.sample_surface(surface.mesh(), count, seed=np.random.default_rng(seed))
    roots, _, _ = attach(surface, roots)
    _, guides = cKDTree(guide_roots).query(roots, k=3)
    weights = _barycentric(roots, guide_roots[guides])
    return RenderStrands(roots, guides.astype(np.int64), weights)


def _barycentric(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Barycentric weights (k, 3) of `points` (k, 3) projected into `triangles` (k, 3, 3), clipped
    into the triangle; a degenerate triangle falls back to inverse-distance weights."""
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    e1, e2, d = b - a, c - a, points - a
    d11, d12, d22 = (e1 * e1).sum(1), (e1 * e2).sum(1), (e2 * e2).sum(1)
    p1, p2 = (d * e1).sum(1), (d * e2).sum(1)
    det = d11 * d22 - d12 * d12
    ok = det > 1e-12 * np.maximum(d11 * d22, 1e-300)
    safe = np.where(ok, det, 1.0)
    v, w = (d22 * p1 - d12 * p2) / safe, (d11 * p2 - d12 * p1) / safe
    weights = np.clip(np.stack([1.0 - v - w, v, w], axis=1), 0.0, None)
    distance = np.linalg.norm(triangles - points[:, None, :], axis=2)
    inverse = 1.0 / np.maximum(distance, 1e-12)
    weights = np.where(ok[:, None] & (weights.sum(1, keepdims=True) > 0), weights, inverse)
    return weights / weights.sum(axis=1, keepdims=True)


def interpolate(render: RenderStrands, guides: np.ndarray, render_roots: np.ndarray,
                guide_roots: np.ndarray | None = None) -> np.ndarray:
    """Render strand points (R, n, 3): each render root plus the weighted blend of its guides'
    shapes relative to their roots. `guides` (G, n, 3) are the guide strands' points at one
    instant, `guide_roots` (G, 3) their roots (default: their first points), `render_roots`
    (R, 3) the render roots at the same instant."""
    offsets = guides - (guides[:, :1, :] if guide_roots is None else guide_roots[:, None, :])
    out = np.empty((len(render_roots),) + guides.shape[1:])
    _blend(np.ascontiguousarray(render.weights, dtype=float), np.ascontiguousarray(render.guides),
           np.ascontiguousarray(offsets), np.ascontiguousarray(render_roots, dtype=float), out)
    return out


@njit(cache=True, nogil=True)
def _blend(weights, guides, offsets, roots, out):
    """out[r] = roots[r] + sum_k weights[r, k] offsets[guides[r, k]], the sum in k's order (the
    same sums as numpy's einsum over the gathered offsets): one pass over the render strands,
    where einsum gathered every guide's offsets first (a frame of 100,000 render strands of 145
    points: 0.24 s against 5.2 s and 1 GB of temporaries)."""
    for r in range(out.shape[0]):
        for i in range(out.shape[1]):
            for c in range(3):
                acc = weights[r, 0] * offsets[guides[r, 0], i, c]
                for k in range(1, guides.shape[1]):
                    acc += weights[r, k] * offsets[guides[r, k], i, c]
                out[r, i, c] = roots[r, c] + acc
