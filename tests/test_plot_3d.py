"""``vesicle plot-branch FILE --view 3d`` (vesicle/plotting/surface3d.py): a labelled point of a
branch file revolved about the axis, optionally displaced along its stored azimuthal mode, and
a 3D result (.vti, .vtp) contoured; bad options as one line naming the option. On a synthetic
two-point branch file (a tanh ball; label 2 stores the m = 1 translation field as its mode)
and a tanh sphere on a small eighth box: a few seconds."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner
from helpers import BALL_CENTRE, scene_data, tanh_ball, translation_field

from vesicle.cli import main as vesicle
from vesicle.continuation.start import grid_for
from vesicle.io.branch_writer import BranchWriter
from vesicle.io.schema import POINTS
from vesicle.scene.loader import load_scene


@pytest.fixture(scope="module")
def branch_file(tmp_path_factory):
    scene = load_scene(None, data=scene_data(name="ball3d"))
    grid = grid_for(scene)
    eps = scene.model.eps
    path = tmp_path_factory.mktemp("plot3d") / "ball3d.h5"
    writer = BranchWriter(path, scene, grid, 4, "superlu", tangent_size=grid.size + 2)
    mode = writer.append_mode(translation_field(grid, eps))
    finite = {c.name: 1.0 for c in POINTS.columns if c.required}
    rows = [dict(kind="start", type="EP", label=1, stable=1, stable_3d=1, unstable_sector=-1),
            dict(kind="end", type="EP", label=2, stable=1, stable_3d=0, unstable_sector=1,
                 morse_3d=2, mode_3d=mode)]
    for k, fields in enumerate(rows):
        writer.append_point({**finite, "beta": 6.0 + 0.1 * k, "leg": 0, "branch": 0,
                             "shape": "ball", "state": json.dumps({"z_centre": BALL_CENTRE}),
                             **fields}, tanh_ball(grid, eps), tangent=np.zeros(grid.size + 2))
    writer.close()
    return path


def run(*args):
    return CliRunner().invoke(vesicle, ["plot-branch", *map(str, args)])


def refused(result, *words):
    """Exit 2 and one line on stderr holding ``words``."""
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    for word in words:
        assert word in lines[0], lines[0]


def written_png(result, stem):
    assert result.exit_code == 0, result.output
    png = stem.with_suffix(".png")
    assert str(png) in result.stdout and png.stat().st_size > 5000
    assert stem.with_suffix(".pdf").stat().st_size > 1000


def test_a_labelled_point_is_drawn_revolved(branch_file, tmp_path):
    written_png(run(branch_file, "--view", "3d", "--out", tmp_path / "one"), tmp_path / "one")


def test_a_point_with_its_stored_mode_is_drawn(branch_file, tmp_path):
    stem = tmp_path / "mode"
    written_png(run(branch_file, "--view", "3d", "--label", 2, "--mode", 1, "--amplitude", 0.1,
                    "--out", stem), stem)


def test_the_default_output_is_beside_the_file(branch_file):
    result = run(branch_file, "--view", "3d")
    written_png(result, branch_file.with_name("ball3d-3d"))


def test_the_translation_mode_moves_the_ball_rigidly(branch_file):
    """psi = -d phi/dr with m = 1 is a translation along +x: every vertex moves outward by
    amplitude r_max n_x, n the ball's exact normal."""
    from vesicle.io.branch_reader import read_branch
    from vesicle.plotting.surface3d import branch_membrane

    branch = read_branch(branch_file)
    still = branch_membrane(branch, 2)
    moved = branch_membrane(branch, 2, m=1, amplitude=0.1)
    x, y, z = still.points.T
    n_x = x / np.sqrt(x**2 + y**2 + (z - BALL_CENTRE) ** 2)
    expected = 0.1 * float(np.max(np.hypot(x, y)))
    error = np.max(np.abs(moved.shift - expected * n_x)) / expected
    assert error < 0.01, error  # the splines of a tanh profile at eps = 1.6 h
    # and the vertices did move by it along the normals
    assert np.allclose(np.linalg.norm(moved.points - still.points, axis=1), np.abs(moved.shift))


def test_a_bad_view_is_one_line_naming_the_option(branch_file):
    refused(run(branch_file, "--view", "4d"), "--view", "4d", "branch, 3d")


def test_a_mode_the_point_does_not_store_is_one_line_naming_the_option(branch_file):
    refused(run(branch_file, "--view", "3d", "--mode", "1"), "--mode 1", "label 1",
            "no azimuthal eigenmode", "labels storing one of m = 1: 2")
    refused(run(branch_file, "--view", "3d", "--label", "2", "--mode", "2"), "--mode 2",
            "the mode of sector m = 1", "no labelled point")


def test_other_misuses_are_one_line_naming_the_option(branch_file, tmp_path):
    refused(run(branch_file, "--view", "3d", "--label", "9"), "--label", "no point has label 9")
    refused(run(branch_file, "--mode", "1"), "--mode", "goes with --view 3d")
    refused(run(branch_file, "--view", "3d", "--amplitude", "0.2"), "--amplitude", "--mode")
    refused(run(branch_file, "--view", "3d", "--label", "2", "--mode", "1", "--amplitude", "-1"),
            "--amplitude must be positive")


# ------------------------------------------------------------------------- 3D results
@pytest.fixture(scope="module")
def image_file(tmp_path_factory):
    """The tanh sphere of radius 1 (eps = 0.1) on the eighth box of 16^3, written as .vti."""
    from vesicle.io.vtk_image import write_image
    from vesicle.models.cartesian.grid import CartesianGrid

    grid = CartesianGrid((16, 16, 16), 1.4 / 16, ("mirror",) * 3)
    x, y, z = grid.coordinates()
    u = np.tanh((1.0 - np.sqrt(x**2 + y**2 + z**2)) / (math.sqrt(2.0) * 0.1))
    path = tmp_path_factory.mktemp("image") / "sphere.vti"
    write_image(path, grid, u)
    return path, grid, u


def test_an_image_reads_back_as_written(image_file):
    from vesicle.io.vtk_image import read_image, unfolded

    path, grid, u = image_file
    field, origin, h = read_image(path)
    full, first = unfolded(grid, u)
    assert np.array_equal(field, full) and origin == first and h == grid.h


def test_a_3d_result_is_drawn_from_its_contour(image_file, tmp_path):
    pytest.importorskip("vtk")
    from vesicle.plotting.surface3d import membrane_of

    path = image_file[0]
    surface = membrane_of(path)
    area = 0.5 * np.sum(np.linalg.norm(np.cross(*(surface.points[surface.triangles[:, k]]
                                                  - surface.points[surface.triangles[:, 0]]
                                                  for k in (1, 2))), axis=1))
    assert abs(area / (4 * math.pi) - 1.0) < 0.02, area  # the whole sphere, not an eighth
    stem = tmp_path / "sphere"
    written_png(run(path, "--view", "3d", "--out", stem), stem)


def test_a_3d_result_takes_no_label_or_mode(image_file):
    refused(run(image_file[0], "--view", "3d", "--mode", "1"), "--mode", "3D result")
    refused(run(image_file[0], "--view", "3d", "--label", "1"), "--label", "3D result")


def test_a_file_that_is_not_image_data_is_one_line(tmp_path):
    bad = tmp_path / "bad.vti"
    bad.write_text("<VTKFile type='PolyData'></VTKFile>")
    refused(run(bad, "--view", "3d"), "bad.vti", "not VTK image data")


def test_a_large_surface_is_decimated_for_the_picture(image_file):
    """mplot3d sorts every facet: above MAX_TRIANGLES the drawing takes VTK's decimation."""
    pytest.importorskip("vtk")
    from vesicle.plotting.surface3d import fewer_triangles, membrane_of

    surface = membrane_of(image_file[0])
    points, triangles = fewer_triangles(surface.points, surface.triangles, limit=500)
    assert len(triangles) < 0.6 * len(surface.triangles) and len(triangles) <= 600
    assert triangles.max() < len(points)
    radius = np.linalg.norm(points, axis=1)
    assert np.all(np.abs(radius - 1.0) < 0.05)  # still the unit sphere
    same = fewer_triangles(surface.points, surface.triangles, limit=len(surface.triangles))
    assert same[1] is surface.triangles
