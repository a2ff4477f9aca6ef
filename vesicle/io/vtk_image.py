"""The Cartesian field as VTK XML image data (.vti), the format ParaView opens as a uniform grid
(its Contour filter at phi = 0 draws the membrane).

The arrays are written by ``vesicle.io.vtk`` (inline, zlib-compressed, VTK's own layout).
VTK orders image points with x fastest, so the (x, y, z) C-ordered field is written
transposed. ``unfold`` mirrors a half, quarter or eighth box into the whole body, so that
what ParaView shows is the vesicle and not a corner of it.
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from vesicle.errors import StorageError
from vesicle.io.vtk import TYPES, data_array, decode
from vesicle.models.cartesian.grid import CartesianGrid


def unfolded(grid: CartesianGrid, u: np.ndarray) -> tuple[np.ndarray, list[float]]:
    """The field mirrored across every mirror axis's plane at 0, and the new first node's coordinates."""
    u = np.asarray(u, dtype=np.float64).reshape(grid.shape)
    origin = []
    for a in range(3):
        first = float(grid.axis(a)[0])
        if grid.symmetry[a] == "mirror":
            u = np.concatenate([np.flip(u, axis=a), u], axis=a)
            first = -first - (grid.shape[a] - 1) * grid.h
        origin.append(first)
    return u, origin


def image_xml(grid: CartesianGrid, fields: dict[str, np.ndarray], unfold: bool = True,
              field_data: dict | None = None) -> str:
    """A .vti document of grid-shaped ``fields`` (name -> array), the first one the active scalars."""
    arrays, origin = {}, [float(grid.axis(a)[0]) for a in range(3)]
    for name, values in fields.items():
        values, origin_ = unfolded(grid, values) if unfold else (np.reshape(values, grid.shape), origin)
        arrays[name] = values
    origin = origin_ if unfold else origin
    shape = next(iter(arrays.values())).shape
    extent = " ".join(f"0 {n - 1}" for n in shape)
    h = grid.h
    lines = ['<?xml version="1.0"?>\n',
             '<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" '
             'header_type="UInt64" compressor="vtkZLibDataCompressor">\n',
             f'  <ImageData WholeExtent="{extent}" Origin="{origin[0]!r} {origin[1]!r} {origin[2]!r}" '
             f'Spacing="{h!r} {h!r} {h!r}">\n']
    if field_data:
        lines.append("    <FieldData>\n")
        lines += [data_array(key, np.atleast_1d(np.asarray(value, dtype=np.float64)), "      ")
                  for key, value in field_data.items()]
        lines.append("    </FieldData>\n")
    lines.append(f'    <Piece Extent="{extent}">\n')
    lines.append(f"      <PointData Scalars={quoteattr(next(iter(arrays)))}>\n")
    # x fastest: the transpose of the C-ordered (x, y, z) array, flattened
    lines += [data_array(name, np.ascontiguousarray(values.transpose(2, 1, 0)).ravel(), "        ")
              for name, values in arrays.items()]
    lines += ["      </PointData>\n", "      <CellData>\n      </CellData>\n", "    </Piece>\n",
              "  </ImageData>\n", "</VTKFile>\n"]
    return "".join(lines)


def write_image(path: str | Path, grid: CartesianGrid, u: np.ndarray, unfold: bool = True,
                extra: dict[str, np.ndarray] | None = None, field_data: dict | None = None) -> Path:
    """phi (and ``extra`` grid fields) as a .vti file at ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(image_xml(grid, {"phi": u, **(extra or {})}, unfold, field_data))
    return path


def read_image(path: str | Path) -> tuple[np.ndarray, list[float], float]:
    """phi of a .vti written by ``write_image`` as a C-ordered (x, y, z) array, with its first
    node's coordinates and the spacing; a file that is not such image data is a StorageError."""
    import xml.etree.ElementTree as ET

    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as error:
        raise StorageError(f"{path}: not VTK XML image data ({error})") from None
    image = root.find("ImageData")
    array = None if image is None else image.find("Piece/PointData/DataArray[@Name='phi']")
    if root.get("type") != "ImageData" or array is None:
        raise StorageError(f"{path}: not VTK image data with a point array 'phi'")
    spacing = {float(v) for v in image.get("Spacing").split()}
    if len(spacing) != 1:
        raise StorageError(f"{path}: the spacing is not the same along every axis ({sorted(spacing)})")
    bounds = [int(v) for v in image.get("WholeExtent").split()]
    shape = tuple(hi - lo + 1 for lo, hi in zip(bounds[::2], bounds[1::2]))
    dtypes = {name: dtype for dtype, name in TYPES.items()}
    values = decode(array.text or "", dtypes[array.get("type")])
    if values.size != np.prod(shape):
        raise StorageError(f"{path}: {values.size} values for an image of {shape} points")
    # x fastest on disk: the transpose back to (x, y, z)
    field = np.ascontiguousarray(values.reshape(shape[::-1]).transpose(2, 1, 0), dtype=np.float64)
    return field, [float(v) for v in image.get("Origin").split()], spacing.pop()
