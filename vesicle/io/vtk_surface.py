"""The membrane of a Cartesian field as a triangulated surface (.vtp): the zero level set of
phi, by VTK's flying-edges marching cubes (vtkFlyingEdges3D), on the field unfolded to the
whole body (``vesicle.io.vtk_image.unfolded``).

Why VTK: it is the library ParaView itself contours with, so the surface is the one a user's
Contour filter at phi = 0 would draw, and it is already what the tests read the files back
with. It is imported only here and only when a surface is asked for (it is a test extra, not
a core dependency); without it ``membrane`` raises ``OutputError`` saying so. The file is
written by ``vesicle.io.vtk.write_polydata`` (the tool's own VTK XML writer).

A periodic axis is rolled so that its node plane with the lowest max phi is the box's first
(a body crossing the seam is then drawn in one piece, its coordinates shifted by whole
periods), and the first plane is repeated after the last, so that a body spanning the
periodic direction (a cylinder) is at least continuous across the seam. ``surface_area`` and
``enclosed_volume`` are the triangle sums (the divergence theorem for the volume, only
defined for a closed surface: every edge shared by two triangles), checked against the phase
field's own S and V in tests/test_cartesian_surface.py. ``total_mean_curvature`` (the integral
of H dA) gives the phase field's volume excess over the level set's, (pi^2 / 6) eps^2 times it
for a tanh profile, so that V can be compared with the surface's volume on any shape.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vesicle.errors import OutputError
from vesicle.io.vtk import write_polydata
from vesicle.io.vtk_image import unfolded
from vesicle.models.cartesian.grid import CartesianGrid


@dataclass(frozen=True)
class Surface:
    points: np.ndarray  # (N, 3)
    triangles: np.ndarray  # (T, 3) indices into points

    @property
    def area(self) -> float:
        return surface_area(self.points, self.triangles)

    @property
    def mean_curvature_integral(self) -> float:
        """The integral of H = (k1 + k2)/2 over the surface (nan when it is not closed)."""
        return total_mean_curvature(self.points, self.triangles) if self.closed else float("nan")

    @property
    def closed(self) -> bool:
        """Every edge is shared by exactly two triangles."""
        edges = np.sort(self.triangles[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
        _, counts = np.unique(edges, axis=0, return_counts=True)
        return bool(counts.size) and bool(np.all(counts == 2))

    @property
    def volume(self) -> float:
        """The enclosed volume (nan when the surface is not closed)."""
        return enclosed_volume(self.points, self.triangles) if self.closed else float("nan")


def require_vtk():
    """VTK's modules this file uses; OutputError when VTK is not installed."""
    try:
        import vtk
        from vtk.util.numpy_support import numpy_to_vtk, vtk_to_numpy
    except ImportError as error:
        raise OutputError("the membrane surface needs VTK (pip install vtk): "
                          f"it is contoured by vtkFlyingEdges3D ({error})") from None
    return vtk, numpy_to_vtk, vtk_to_numpy


def whole_body(grid: CartesianGrid, u: np.ndarray) -> tuple[np.ndarray, list[float]]:
    """The field on the whole body (mirror axes unfolded; each periodic axis rolled to put its
    most outside plane first, then closed by repeating it) and its first node's coordinates."""
    full, origin = unfolded(grid, u)
    for a in range(3):
        if grid.symmetry[a] == "periodic":
            others = tuple(b for b in range(3) if b != a)
            shift = int(np.argmin(full.max(axis=others)))
            full = np.roll(full, -shift, axis=a)
            origin[a] += shift * grid.h
            full = np.concatenate([full, np.take(full, [0], axis=a)], axis=a)
    return full, origin


def membrane(grid: CartesianGrid, u: np.ndarray, level: float = 0.0) -> Surface:
    """The level set phi = ``level`` of the field ``u`` on ``grid``, as triangles."""
    full, origin = whole_body(grid, u)
    return contour(full, origin, grid.h, level)


def contour(full: np.ndarray, origin, h: float, level: float = 0.0) -> Surface:
    """The level set of a whole-body (x, y, z) array with first node ``origin`` and spacing ``h``
    (a field read back from a .vti file, ``vtk_image.read_image``)."""
    vtk, numpy_to_vtk, vtk_to_numpy = require_vtk()
    image = vtk.vtkImageData()
    image.SetDimensions(*full.shape)
    image.SetOrigin(*origin)
    image.SetSpacing(h, h, h)
    # VTK's points run x fastest: the C-ordered (x, y, z) array transposed
    scalars = numpy_to_vtk(np.ascontiguousarray(full.transpose(2, 1, 0)).ravel(), deep=True)
    scalars.SetName("phi")
    image.GetPointData().SetScalars(scalars)
    edges = vtk.vtkFlyingEdges3D()
    edges.SetInputData(image)
    edges.SetValue(0, float(level))
    edges.ComputeNormalsOff()
    edges.ComputeGradientsOff()
    edges.ComputeScalarsOff()
    edges.Update()
    output = edges.GetOutput()
    if output.GetNumberOfPoints() == 0:
        return Surface(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))
    points = vtk_to_numpy(output.GetPoints().GetData()).astype(np.float64)
    polys = output.GetPolys()
    offsets = vtk_to_numpy(polys.GetOffsetsArray())
    if not np.all(np.diff(offsets) == 3):  # flying edges emits triangles only
        raise OutputError("the contour is not made of triangles")
    triangles = vtk_to_numpy(polys.GetConnectivityArray()).astype(np.int64).reshape(-1, 3)
    return Surface(points, triangles)


def surface_area(points: np.ndarray, triangles: np.ndarray) -> float:
    p0, p1, p2 = (points[triangles[:, i]] for i in range(3))
    return float(0.5 * np.sum(np.linalg.norm(np.cross(p1 - p0, p2 - p0), axis=1)))


def enclosed_volume(points: np.ndarray, triangles: np.ndarray) -> float:
    """|sum p0 . (p1 x p2)| / 6: the volume a closed, consistently oriented surface encloses."""
    p0, p1, p2 = (points[triangles[:, i]] for i in range(3))
    return float(abs(np.sum(np.einsum("ij,ij->i", p0, np.cross(p1, p2)))) / 6.0)


def total_mean_curvature(points: np.ndarray, triangles: np.ndarray) -> float:
    """(1/2) sum over edges of length times signed dihedral angle: the discrete integral of
    (k1 + k2)/2 on a closed, consistently oriented surface (Steiner's formula for polyhedra),
    its sign taken so that the enclosed volume is positive (a sphere of radius R gives 4 pi R)."""
    p0, p1, p2 = (points[triangles[:, i]] for i in range(3))
    normals = np.cross(p1 - p0, p2 - p0)
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    # each half-edge (a -> b) of triangle t; its twin (b -> a) lies in the neighbour
    tails = triangles.ravel()
    heads = triangles[:, [1, 2, 0]].ravel()
    owner = np.repeat(np.arange(len(triangles)), 3)
    # sorted by (tail, head), and by (head, tail): the i-th of the second is the twin of the i-th
    # of the first (on a closed oriented surface the reversed half-edges are the same set)
    first, second = np.lexsort((heads, tails)), np.lexsort((tails, heads))
    keep = tails[first] < heads[first]  # each edge once
    first, second = first[keep], second[keep]
    n1, n2 = normals[owner[first]], normals[owner[second]]
    edge = points[heads[first]] - points[tails[first]]
    length = np.linalg.norm(edge, axis=1)
    angle = np.arctan2(np.einsum("ij,ij->i", np.cross(n1, n2), edge) / length, np.einsum("ij,ij->i", n1, n2))
    orientation = np.sign(np.sum(np.einsum("ij,ij->i", p0, np.cross(p1, p2))))
    return float(orientation * 0.5 * np.sum(length * angle))


def write_surface(path: str | Path, grid: CartesianGrid, u: np.ndarray,
                  field_data: dict | None = None) -> tuple[Path, Surface]:
    """The membrane of ``u`` as a .vtp file at ``path``, with its area and volume as field data."""
    surface = membrane(grid, u)
    data = {"surface_area": surface.area, "surface_volume": surface.volume, **(field_data or {})}
    return write_polydata(path, surface.points, surface.triangles, field_data=data), surface
