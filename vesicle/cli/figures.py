"""The commands that draw result files: ``plot-diagram``, ``plot-phase`` and ``plot-branch``."""

from __future__ import annotations

from pathlib import Path

import click

from vesicle.cli.app import (
    OneLinePath,
    global_options,
    handle_errors,
    main,
)


@main.command("plot-diagram")
@click.argument("paths", nargs=-1, required=True,
                type=click.Path(path_type=Path))
@click.option("--out", "out_path", type=OneLinePath(dir_okay=False, path_type=Path), default=None,
              help="Output file stem (writes .png and .pdf); default: PATH/diagram.")
@click.option("--x", "x", type=click.Choice(["beta", "alpha", "v", "c0", "parameter"]),
              default="beta", show_default=True,
              help="Horizontal axis: the area beta, the volume alpha, the reduced volume v "
                   "(the one the y energy pairs with: phase field for W and e, the sharp "
                   "limit's for e_sharp; the axis label says which), the spontaneous "
                   "curvature c0, or the runs' own continuation parameter.")
@click.option("--y", "y", type=click.Choice(["W", "e", "e_sharp"]), default=None,
              help="Vertical axis: the bending energy W (default), the reduced energy e, or "
                   "the sharp-limit (eps -> 0) reduced energy where recorded "
                   "(continuation.sharp_limit).")
@click.option("--energy", type=click.Choice(["W", "e"]), default=None,
              help="The same as --y W or --y e (kept from earlier versions).")
@click.option("--colour-by", "--color-by", "colour_by",
              type=click.Choice(["shape", "branch", "file"]), default="shape",
              show_default=True,
              help="A colour per shape class (the same in every figure, bounded in number "
                   "however many files), per branch (curves that coincide across files or "
                   "legs are one) or per file.")
@click.option("--xlim", type=(float, float), default=None, metavar="LO HI",
              help="Horizontal range shown (thumbnails only of points inside).")
@click.option("--ylim", type=(float, float), default=None, metavar="LO HI",
              help="Vertical range shown; default: fits the points inside --xlim.")
@click.option("--thumbnails/--no-thumbnails", default=True, show_default=True,
              help="Add a strip of numbered shape thumbnails at one scale.")
@click.option("--merge/--no-merge", default=True, show_default=True,
              help="Draw curves that coincide on the page (same shape, within 1.5 pt) "
                   "once; --no-merge draws every file's own.")
@global_options
@handle_errors
def plot_diagram(paths, out_path, x, y, energy, colour_by, xlim, ylim, thumbnails, merge):
    """Draw the energy diagram (the paper's Fig. 6) from branch files alone.

    PATHS are branch files or folders searched recursively for them. In reduced units,
    as the literature draws it: --x v --y e (the sphere at v = 1, e = 1 marked);
    one file's own colour: --colour-by file; a part: --xlim 5 7.5.

    \b
    Example:
      vesicle plot-diagram runs/
    """
    from vesicle.plotting import plot_diagram as draw

    written = draw(list(paths), out=out_path, energy=energy, y=y, thumbnails=thumbnails,
                   x=x, colour_by=colour_by, xlim=xlim, ylim=ylim, merge=merge)
    for path in written:
        click.echo(str(path))


@main.command("plot-phase")
@click.argument("paths", nargs=-1, required=True,
                type=OneLinePath(exists=True, path_type=Path))
@click.option("--out", "out_path", type=OneLinePath(dir_okay=False, path_type=Path), default=None,
              help="Output file stem (writes .png and .pdf); default: PATH/phase-diagram.")
@click.option("--resolution", type=click.IntRange(min=2), default=200, show_default=True,
              help="Values of v at which the ground state is compared.")
@click.option("--shapes/--no-shapes", default=True, show_default=True,
              help="Draw the ground state's shape small in each region.")
@global_options
@handle_errors
def plot_phase(paths, out_path, resolution, shapes):
    """Draw the (v, c0) phase diagram of the spontaneous-curvature model from files alone:
    regions coloured by the ground state's shape class (the lowest stable branch found at
    each v and c0), transition lines where branches cross, fold lines where stable
    branches end (and the fold curves of vesicle fold-curve files).

    PATHS are branch files (continuations in the reduced volume at several c0, e.g. a
    sweep's folder) and fold-curve files, or folders searched recursively for them.

    \b
    Example:
      vesicle plot-phase runs/sc-phase
    """
    from vesicle.plotting.phase_diagram import plot_phase as draw

    for path in draw(list(paths), out=out_path, resolution=resolution, shapes=shapes):
        click.echo(str(path))



@main.command("plot-branch")
@click.argument("file", type=click.Path(path_type=Path))
@click.option("--out", "out_path", type=OneLinePath(dir_okay=False, path_type=Path), default=None,
              help="Output file stem (writes .png and .pdf); default: FILE without .h5.")
@click.option("--shapes", type=int, default=6, show_default=True,
              help="How many shapes of the branch to show.")
@click.option("--colour-by", "--color-by", "colour_by", type=click.Choice(["shape", "file"]),
              default="shape", show_default=True,
              help="Colour the curve by shape class, or in one colour.")
@click.option("--view", default="branch", show_default=True,
              help="branch: the branch and its shapes; 3d: one membrane in 3D (a labelled "
                   "point revolved about the axis, or a 3D result FILE.vti / FILE.vtp).")
@click.option("--label", type=int, default=None,
              help="With --view 3d: the labelled point drawn (default: label 1).")
@click.option("--mode", "mode", type=int, default=None, metavar="M",
              help="With --view 3d: displace the point along its stored eigenmode of "
                   "azimuthal sector M.")
@click.option("--amplitude", type=float, default=None,
              help="With --mode: the largest displacement as a fraction of the body's "
                   "widest radius (default 0.08).")
@global_options
@handle_errors
def plot_branch(file, out_path, shapes, colour_by, view, label, mode, amplitude):
    """Draw one branch: energy against beta with its shape sequence (Figs. 7-21),
    density plots and 3D views of the surface of revolution (Fig. 5). With --view 3d,
    one membrane in 3D (FILE-3d.png): the point with --label, displaced along its stored
    mode with --mode M, or a 3D result FILE.vti or FILE.vtp (python -m vesicle.cli.cartesian).

    \b
    Example:
      vesicle plot-branch runs/torus/torus.h5 --shapes 5
    """
    from vesicle.errors import ConfigError
    from vesicle.plotting import plot_branch as draw
    from vesicle.plotting import surface3d

    if surface3d.check_view(view) == "3d":
        if amplitude is not None and mode is None:
            raise ConfigError("--amplitude: goes with --mode")
        options = {} if amplitude is None else {"amplitude": amplitude}
        written = surface3d.plot_3d(file, out=out_path, label=label, m=mode, **options)
    else:
        given = [name for name, value in (("--label", label), ("--mode", mode),
                                          ("--amplitude", amplitude)) if value is not None]
        if given:
            raise ConfigError(f"{given[0]}: goes with --view 3d")
        written = draw(file, out=out_path, shapes=shapes, colour_by=colour_by)
    for path in written:
        click.echo(str(path))
