"""python -m hycloth: pictures, summaries and exports of a run's output file (no MPI needed).

    python -m hycloth render run.h5 -o frame.png [--step K] [--color strain|implicit|rank|layers|plain]
    python -m hycloth render run.h5 --movie run.gif [--every N] [--fps F]
    python -m hycloth plot run.h5 -o stats.png
    python -m hycloth info run.h5 [--no-verify]
    python -m hycloth export run.h5 --format obj|ply|vtu|abc [-o DIR|PATTERN|FILE] [--step K | --every N | --all]

A file that cannot be read (not hycloth output, truncated, damaged: its checksums do not match)
gives one line naming it and what could not be read, and exit status 1; a reader that goes away
(`info run.h5 | head -1`) ends it quietly with status 141, as SIGPIPE ends other tools."""
import argparse
import os
import sys

PROG = "python -m hycloth"
EXAMPLES = """examples:
  python -m hycloth render run.h5 -o frame.png                 the last step, coloured by strain
  python -m hycloth render run.h5 -o f.png --step 100 --color plain
  python -m hycloth render run.h5 --movie run.gif --every 2    every other output step
  python -m hycloth plot run.h5 -o stats.png                   energy, implicit share, KSP iterations
  python -m hycloth info run.h5                                and checks every dataset's checksum
  python -m hycloth export run.h5 --format obj -o frames/      frames/run_000000.obj, ... (Blender)
  python -m hycloth export run.h5 --format vtu -o vtu/         vtu/run_NNNNNN.vtu and vtu/run.pvd (ParaView)
Each command has its own --help."""


class CommandError(Exception):
    """A problem with an argument or a file, reported as one line naming it."""


def size_argument(text):
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not WIDTHxHEIGHT in pixels, e.g. 1024x768") from None
    if not (16 <= width <= 8192 and 16 <= height <= 8192):
        raise argparse.ArgumentTypeError(f"'{text}': width and height must be 16 to 8192 pixels")
    return width, height


def positive_int(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"'{text}' must be at least 1")
    return value


def writable(option, path):
    """The output path, if its directory exists (else a CommandError naming the option)."""
    directory = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(directory):
        raise CommandError(f"{option} {path}: directory {directory} does not exist")
    return path


def open_results(path, allow_incomplete):
    import hycloth

    try:
        return hycloth.open(path, allow_incomplete=allow_incomplete)
    except hycloth.ResultsError as e:
        hint = "" if allow_incomplete or "did not finish" not in str(e) else " (or pass --incomplete)"
        raise CommandError(f"{e}{hint}") from None
    except FileNotFoundError as e:
        raise CommandError(str(e)) from None


def command_render(args):
    from . import render
    from .results import ResultsError

    if args.output is None and args.movie is None:
        raise CommandError("say where to draw: -o frame.png, --movie run.gif, or both")
    output = writable("-o", args.output) if args.output else None
    movie = writable("--movie", args.movie) if args.movie else None
    if output and not output.lower().endswith(".png"):
        raise CommandError(f"-o {output}: the frame is written as PNG; name it .png")
    with open_results(args.file, args.incomplete) as results:
        try:
            if output:
                step = results.resolve_step(args.step)
                render.render_png(results, output, step, args.color, args.size, args.dpi)
                print(f"Wrote {output} (step {step})")
            if movie:
                frames = render.render_movie(results, movie, args.color, args.every, args.fps, args.size, args.dpi)
                print(f"Wrote {movie} ({frames} frames)")
        except ResultsError as e:
            if "has no output step" in str(e):
                raise CommandError(f"--step {args.step}: {e}") from None
            raise CommandError(f"--color {args.color}: {e}" if "colouring" in str(e) else str(e)) from None
        except (RuntimeError, ValueError) as e:
            raise CommandError(str(e)) from None


def command_plot(args):
    from . import plot
    from .results import ResultsError

    output = writable("-o", args.output)
    with open_results(args.file, args.incomplete) as results:
        try:
            steps = plot.plot_stats(results, output, args.size, args.dpi)
        except ResultsError as e:
            raise CommandError(str(e)) from None
    print(f"Wrote {output} ({steps} steps)")


def command_info(args):
    with open_results(args.file, True) as results:
        # read the whole file first: a damaged one says so, and prints no summary
        datasets = None if args.no_verify else results.verify()
        lines = [results.summary()]
    if datasets is None:
        lines.append("  checksums: not verified (--no-verify)")
    elif results.checksummed:
        lines.append(f"  checksums: all {datasets} datasets read and match their CRC-32")
    else:
        lines.append(f"  checksums: none (written by a hycloth before checksums): {datasets} datasets read, "
                     f"but damage to their data cannot be detected")
    print("\n".join(lines))


# the command-line spelling of export()'s arguments, for its errors
EXPORT_FLAGS = {"output": "-o", "format": "--format", "steps": "--step", "every": "--every", "binary": "--ascii"}


def command_export(args):
    from . import export

    try:
        export.check_format(args.format, binary=not args.ascii)  # abc is refused before the file is read
        with open_results(args.file, args.incomplete) as results:
            done = export.export(results, args.output, args.format, steps=args.step, every=args.every, binary=not args.ascii)
    except export.ExportError as e:
        if e.argument not in EXPORT_FLAGS:  # the run's own data
            raise CommandError(f"{e.value}: {e.message}") from None
        value = "" if e.argument == "binary" else f" {e.value}"
        raise CommandError(f"{EXPORT_FLAGS[e.argument]}{value}: {e.message}") from None
    except OSError as e:  # a directory that cannot be made or written, a full disk
        raise CommandError(f"-o {args.output or os.path.dirname(os.path.abspath(args.file))}: {e}") from None
    files, steps = done.files, done.steps
    if len(files) == 1:
        print(f"Wrote {files[0]} (step {steps[0]})")
    else:
        print(f"Wrote {len(files)} {args.format.upper()} files, output steps {steps[0]} to {steps[-1]}: "
              f"{files[0]} ... {os.path.basename(files[-1])}")
    if done.collection:
        print(f"Wrote {done.collection} (the time series: open it in ParaView)")


def parser():
    top = argparse.ArgumentParser(
        prog=PROG, description="Pictures, summaries and exports of a hycloth run's HDF5 output (docs/python.md, docs/export.md).",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = top.add_subparsers(dest="command", metavar="COMMAND", required=True)

    render = commands.add_parser(
        "render", help="draw the cloth of an output step as a PNG, or every step as a movie",
        description="Draw the cloth as lit faces (quads or triangles) in 3D, with its pinned particles and the scene's colliders. "
                    "Colouring by rank or implicit uses the per-step datasets /steps/NNNNNN/rank and implicit.")
    render.add_argument("file", metavar="RUN.h5", help="output file of a hycloth run")
    render.add_argument("-o", "--output", metavar="FRAME.png", help="the frame, as PNG")
    render.add_argument("--step", type=int, default=None, metavar="K",
                        help="output step to draw (default: the last; -1 is the last)")
    render.add_argument("--color", "--colour", choices=("strain", "implicit", "rank", "layers", "plain"), default="strain",
                        help="face colour: strain of its structural springs (default), implicit/explicit, "
                             "owning rank, part of the rest mesh (layers: two colours, so that layers lying on each other "
                             "show apart), or plain")
    render.add_argument("--movie", metavar="OUT.gif|OUT.mp4",
                        help="every output step as an animated GIF (Pillow) or a video (ffmpeg on PATH)")
    render.add_argument("--every", type=positive_int, default=1, metavar="N",
                        help="movie: every N-th output step (and the last); default 1")
    render.add_argument("--fps", type=positive_int, default=10, help="movie: frames per second; default 10")
    render.add_argument("--size", type=size_argument, default=(1024, 768), metavar="WxH",
                        help="picture size in pixels; default 1024x768")
    render.add_argument("--dpi", type=positive_int, default=100, help="dots per inch (text size); default 100")
    render.add_argument("--incomplete", action="store_true", help="draw a file whose run did not finish")
    render.set_defaults(run=command_render)

    plot = commands.add_parser(
        "plot", help="plot energy, implicit fraction and KSP iterations against time",
        description="Plot the /stats table: energies, the share of free particles that are implicit, and the "
                    "KSP iterations of each step, against time.")
    plot.add_argument("file", metavar="RUN.h5", help="output file of a hycloth run")
    plot.add_argument("-o", "--output", metavar="STATS.png", required=True, help="the plot, as PNG")
    plot.add_argument("--size", type=size_argument, default=(1000, 900), metavar="WxH",
                      help="picture size in pixels; default 1000x900")
    plot.add_argument("--dpi", type=positive_int, default=100, help="dots per inch (text size); default 100")
    plot.add_argument("--incomplete", action="store_true", help="plot a file whose run did not finish")
    plot.set_defaults(run=command_plot)

    info = commands.add_parser("info", help="print a summary of an output file",
                               description="Print the size, integrator, steps and a few statistics of a run, after reading "
                                           "every dataset and checking it against its checksum (docs/output.md).")
    info.add_argument("file", metavar="RUN.h5", help="output file of a hycloth run")
    info.add_argument("--no-verify", action="store_true",
                      help="do not read the whole file to check every dataset's checksum (for a large file)")
    info.set_defaults(run=command_info)

    export = commands.add_parser(
        "export", help="write output steps as OBJ or PLY files (Blender), or VTU files and a .pvd (ParaView)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Write one file per output step: positions exact (%.17g, or doubles), the faces as the\n"
                    "output stores them (quads stay quads), per-vertex normals (area-weighted face normals).\n"
                    "Each file is written to a hidden temporary name and renamed when whole (docs/export.md).",
        epilog="""formats:
  obj   Wavefront OBJ: v, vn, f v//vn; Blender imports the sequence STEM_NNNNNN.obj
  ply   PLY, binary little endian (--ascii: text): vertex x y z nx ny nz as double, face lists
  vtu   VTK unstructured grid through meshio, with velocity, normal, mass, pinned, rank, implicit,
        kappa per vertex and strain per face, and STEM.pvd listing the files with their times
        (ParaView opens it as a time series)
  abc   Alembic: refused, no maintained Python binding for Alembic installs here; use obj
output (-o):
  DIR                       DIR/STEM_NNNNNN.EXT, NNNNNN the step (DIR is made if missing)
  PATTERN                   a name with {step}, {frame} (0, 1, ... of the selection) or {stem},
                            e.g. 'frames/cloth_{frame:04d}.obj'
  FILE.EXT                  one file, with --step K
  (none)                    the directory of RUN.h5""")
    export.add_argument("file", metavar="RUN.h5", help="output file of a hycloth run")
    export.add_argument("--format", required=True, type=str.lower, choices=("obj", "ply", "vtu", "abc"),
                        help="file format (abc is refused: see below)")
    export.add_argument("-o", "--output", metavar="DIR|PATTERN|FILE", default=None,
                        help="where to write (default: the directory of RUN.h5)")
    which = export.add_mutually_exclusive_group()
    which.add_argument("--step", type=int, default=None, metavar="K", help="only output step K (-1: the last)")
    which.add_argument("--every", type=positive_int, default=None, metavar="N",
                       help="every N-th output step, and the last")
    which.add_argument("--all", action="store_true", help="every output step (the default)")
    export.add_argument("--ascii", action="store_true", help="PLY: write text rather than binary little endian")
    export.add_argument("--incomplete", action="store_true", help="export a file whose run did not finish")
    export.set_defaults(run=command_export)
    return top


def main(argv=None):
    from .results import ResultsError

    command = "?"
    try:
        args = parser().parse_args(argv)
        command = args.command
        args.run(args)
        sys.stdout.flush()  # a reader that went away shows here, not at exit
    except BrokenPipeError:
        # `info run.h5 | head -1`: nobody reads the rest; say nothing more, and let the exit flush
        # write into /dev/null rather than raise again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except (CommandError, ResultsError) as e:  # ResultsError: a damaged file read past the first checks
        print(f"{PROG} {command}: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
