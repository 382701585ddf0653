"""A run's output steps as files for the tools artists use (docs/export.md): one file per output
step, an OBJ or PLY sequence (Blender, MeshLab, Houdini), or VTU files and a .pvd collection
(ParaView's time series). Alembic is refused: no maintained Python binding for it installs here.

Positions are written so that they read back exactly (%.17g in text, doubles in binary), faces as
the output stores them (quads stay quads), with per-vertex normals: the area-weighted normals of
the faces around the vertex, by the right-hand rule of the faces' corner order. Each file is
written to a hidden temporary name beside it and renamed when whole, so an interrupted export
leaves no half file under a frame's name."""
import contextlib
import os
import string
from dataclasses import dataclass, field
from typing import Iterable, List, Optional, Union
from xml.sax.saxutils import quoteattr

import numpy as np

from .results import Results, ResultsError
from .results import open as open_results

FORMATS = ("obj", "ply", "vtu", "abc")
WRITTEN = ("obj", "ply", "vtu")  # the formats written; abc is refused with ALEMBIC_MISSING
ALEMBIC_MISSING = (
    "Alembic (.abc) cannot be written: no maintained Python binding for Alembic installs here (the "
    "Alembic project publishes none as a package; PyPI's 'alembic' is SQLAlchemy's database migration "
    "tool; Debian 12 packages no Alembic library; docs/export.md). Export an OBJ sequence instead "
    "(--format obj), which Blender imports as a mesh sequence, or VTU (--format vtu) for ParaView; a tool "
    "with Alembic (Blender, Houdini) can convert the sequence to .abc")
# the fields an output pattern may name, e.g. frames/{stem}_{step:06d}.obj
PATTERN_FIELDS = ("stem", "step", "frame")
DEFAULT_NAME = "{stem}_{step:06d}"  # name_000123.obj: the numbering Blender's sequence importers read
ROWS_PER_WRITE = 65536  # text is formatted in blocks of rows, not a Python call per number
CELL_TYPE = {3: "triangle", 4: "quad"}  # meshio's names for the display faces


class ExportError(ValueError):
    """A bad argument to export(): `argument` (output, format, steps, every, binary, or results
    for the run's own data) and its value."""

    def __init__(self, argument: str, value, message: str):
        self.argument, self.value, self.message = argument, value, message
        super().__init__(f"{argument}={value!r}: {message}")


@dataclass
class Exported:
    """What export() wrote: one file per selected output step, in step order, and for VTU the
    .pvd collection that lists them with their times (None for other formats or one named file)."""
    files: List[str] = field(default_factory=list)
    steps: List[int] = field(default_factory=list)
    collection: Optional[str] = None


def check_format(format: str, binary: bool = True) -> str:
    """The format, lower case, if it is one export() writes (and binary=False only for PLY);
    ExportError otherwise (abc: why not)."""
    name = str(format).lower()
    if name == "abc":
        raise ExportError("format", format, ALEMBIC_MISSING)
    if name not in WRITTEN:
        raise ExportError("format", format, f"unknown format; export writes {', '.join(WRITTEN)} (and refuses abc)")
    if not binary and name != "ply":
        raise ExportError("binary", binary, f"only PLY has an ASCII choice; {name.upper()} is written as it always is")
    return name


def export(results: Union[Results, str, os.PathLike], output: Optional[Union[str, os.PathLike]] = None,
           format: str = "obj", steps: Union[None, int, Iterable[int]] = None, every: Optional[int] = None,
           binary: bool = True, allow_incomplete: bool = False) -> Exported:
    """Write output steps of a run as one file per step.

    results: a Results, or the path of an output file (opened and closed here; allow_incomplete
    as for hycloth.open). output: a directory (made if missing, its parent must exist) where
    each step becomes STEM_NNNNNN.EXT (STEM the output file's name, NNNNNN the step); a pattern
    naming {step}, {frame} (0, 1, ... in the selection) or {stem}, e.g. "out/cloth_{frame:04d}.obj";
    or, for one step, the file itself ("last.obj"). None: the output file's directory.
    format: obj, ply or vtu (abc is refused: ALEMBIC_MISSING). steps: None for every output step,
    a step (-1: the last), or a list of them; every: every N-th output step, and the last.
    binary: PLY only, binary little endian (default) or ASCII."""
    format = check_format(format, binary)
    if not isinstance(results, Results):
        with open_results(results, allow_incomplete=allow_incomplete) as opened:
            return export(opened, output, format, steps, every, binary)
    chosen = select_steps(results, steps, every)
    stem = os.path.splitext(os.path.basename(results.path))[0]
    names, single = frame_paths(output, os.path.dirname(os.path.abspath(results.path)), stem, format, chosen)
    frame = FRAME_WRITERS[format](results)
    done = Exported(steps=list(chosen))
    for i, (step, path) in enumerate(zip(chosen, names)):
        positions = results.positions(step)
        if not np.isfinite(positions).all():
            raise ExportError("results", results.path, f"output step {step} has positions that are not finite "
                                                       f"(the run blew up); the files of the steps before it are written")
        comments = [f"hycloth run {os.path.basename(results.path)}, output step {step}, t = {results.time(step)!r} s",
                    f"frame {i + 1} of {len(chosen)}, python -m hycloth export; {len(positions)} vertices, "
                    f"{len(results.mesh.faces)} {results.mesh.face_kind}, per-vertex normals (area-weighted)"]
        with replacing(path) as temporary:
            frame(temporary, step, positions, comments, binary)
        done.files.append(path)
    if format == "vtu" and not single:
        done.collection = write_collection(os.path.join(os.path.dirname(names[0]), f"{stem}.pvd"), results, chosen, names)
    return done


def select_steps(results: Results, steps=None, every=None) -> List[int]:
    """The output steps export() writes, in order: every one (steps and every None), `steps` (one,
    -1 for the last, or a list), or every `every`-th and the last."""
    available = [int(k) for k in results.steps]
    if steps is not None and every is not None:
        raise ExportError("steps", steps, "give steps or every, not both")
    if every is not None:
        if int(every) < 1:
            raise ExportError("every", every, "must be at least 1")
        chosen = available[::int(every)]
        if chosen[-1] != available[-1]:
            chosen.append(available[-1])
        return chosen
    if steps is None:
        return available
    asked = [steps] if np.ndim(steps) == 0 else list(steps)
    chosen = []
    for step in asked:
        try:
            chosen.append(results.resolve_step(int(step)))
        except ResultsError as e:
            raise ExportError("steps", step, str(e)) from None
    if not chosen:
        raise ExportError("steps", steps, f"no output step selected; {results.path} has steps {available[0]} to {available[-1]}")
    if len(set(chosen)) != len(chosen):
        raise ExportError("steps", steps, "a step is selected twice")
    return sorted(chosen)


def frame_paths(output, default_directory, stem, format, steps):
    """The file of each step, and whether `output` named one file (see export())."""
    output = default_directory if output is None else os.fspath(output)
    extension = os.path.splitext(output)[1].lower().lstrip(".")
    if "{" in output:
        names = [expand(output, stem, step, i) for i, step in enumerate(steps)]
        if len(set(names)) != len(names):
            raise ExportError("output", output, f"the pattern gives every one of the {len(steps)} selected steps the same name: "
                                                f"name {{step}} or {{frame}} in it")
        single = False
    elif extension in FORMATS + ("pvd",) and not os.path.isdir(output):
        if len(steps) != 1:
            raise ExportError("output", output, f"names one file, but {len(steps)} output steps are selected: give a "
                                                f"directory, or a pattern naming {{step}}, or select one step")
        names, single = [output], True
    else:
        if not os.path.isdir(output):
            parent = os.path.dirname(os.path.abspath(output))
            if not os.path.isdir(parent):
                raise ExportError("output", output, f"directory {parent} does not exist")
            os.mkdir(output)
        names = [os.path.join(output, expand(f"{DEFAULT_NAME}.{format}", stem, step, i)) for i, step in enumerate(steps)]
        single = False
    for name in names:
        if not name.lower().endswith(f".{format}"):
            raise ExportError("output", output, f"--format {format} writes .{format} files; {os.path.basename(name)} is not one")
        directory = os.path.dirname(os.path.abspath(name))
        if not os.path.isdir(directory):
            raise ExportError("output", output, f"directory {directory} does not exist")
    return names, single


def expand(pattern, stem, step, frame):
    """A pattern's file name for one step; ExportError naming the fields it may use."""
    try:
        used = {name for _, name, _, _ in string.Formatter().parse(pattern) if name is not None}
        if used - set(PATTERN_FIELDS):
            raise KeyError(sorted(used - set(PATTERN_FIELDS))[0])
        return pattern.format(stem=stem, step=step, frame=frame)
    except (KeyError, ValueError, IndexError) as e:
        raise ExportError("output", pattern, f"not a pattern export can fill ({type(e).__name__}: {e}); it may name "
                                             f"{{step}}, {{frame}} and {{stem}}, with a format such as {{step:06d}}") from None


@contextlib.contextmanager
def replacing(path):
    """A temporary path beside `path` to write the file to; renamed over `path` once the block
    ends well (after fsync), removed if it does not, so no half file ever has the final name."""
    directory, name = os.path.split(os.path.abspath(path))
    temporary = os.path.join(directory, f".{name}.{os.getpid()}.tmp")  # hidden, and not named .obj/.ply/.vtu
    with contextlib.suppress(FileNotFoundError):
        os.unlink(temporary)  # left by a killed export of this process id
    try:
        yield temporary
        descriptor = os.open(temporary, os.O_RDONLY)
        try:
            os.fsync(descriptor)
        finally:
            os.close(descriptor)
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise


def vertex_normals(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit normal per vertex: the sum of the vector areas of the faces at it (each face's
    fan of triangles from its corner 0, right-hand rule of its corner order), normalised. A
    vertex whose faces have no area, or that is in none, takes the direction of the whole
    cloth's vector area (+z if that is zero too)."""
    corners = positions[faces]  # (nf, k, 3)
    spokes = corners[:, 1:] - corners[:, :1]
    area = 0.5 * np.cross(spokes[:, :-1], spokes[:, 1:]).sum(axis=1)  # (nf, 3)
    k, n = faces.shape[1], len(positions)
    index = faces.ravel()
    summed = np.stack([np.bincount(index, weights=np.repeat(area[:, d], k), minlength=n) for d in range(3)], axis=1)
    length = np.linalg.norm(summed, axis=1)
    total = area.sum(axis=0)
    fallback = total / np.linalg.norm(total) if np.linalg.norm(total) > 0 else np.array([0.0, 0.0, 1.0])
    flat = length <= 1e-300
    normals = np.divide(summed, length[:, None], out=np.zeros_like(summed), where=~flat[:, None])
    normals[flat] = fallback
    return normals


def write_rows(fh, row_format, array):
    """Each row of `array` formatted with `row_format` (one line), in blocks of rows."""
    for start in range(0, len(array), ROWS_PER_WRITE):
        block = array[start:start + ROWS_PER_WRITE]
        fh.write((row_format * len(block)) % tuple(block.ravel().tolist()))


def one_line(text):
    return " ".join(str(text).split())


class ObjFrame:
    """Wavefront OBJ: comments, v, vn, f v//vn (indices from 1), one object named after the run."""

    def __init__(self, results):
        self.faces, self.stem = results.mesh.faces, os.path.splitext(os.path.basename(results.path))[0]

    def __call__(self, path, step, positions, comments, binary):
        with open(path, "w", encoding="utf-8", newline="\n") as fh:
            fh.writelines(f"# {one_line(line)}\n" for line in comments)
            fh.write(f"o {one_line(self.stem) or 'cloth'}\n")
            write_rows(fh, "v %.17g %.17g %.17g\n", positions)
            write_rows(fh, "vn %.17g %.17g %.17g\n", vertex_normals(positions, self.faces))
            write_rows(fh, "f" + " %d//%d" * self.faces.shape[1] + "\n", np.repeat(self.faces.astype(np.int64) + 1, 2, axis=1))


class PlyFrame:
    """PLY, binary little endian or ASCII: vertex x y z nx ny nz (double), face vertex_indices
    (uchar count, int indices), the comments as header comments."""

    def __init__(self, results):
        self.faces = results.mesh.faces.astype(np.int64)

    def header(self, comments, vertices, binary):
        k = "binary_little_endian" if binary else "ascii"
        lines = ["ply", f"format {k} 1.0"] + [f"comment {one_line(line)}" for line in comments]
        lines += [f"element vertex {vertices}"] + [f"property double {name}" for name in ("x", "y", "z", "nx", "ny", "nz")]
        lines += [f"element face {len(self.faces)}", "property list uchar int vertex_indices", "end_header"]
        return "".join(line + "\n" for line in lines)

    def __call__(self, path, step, positions, comments, binary):
        k = self.faces.shape[1]
        vertices = np.hstack([positions, vertex_normals(positions, self.faces)])
        with open(path, "wb") as fh:
            fh.write(self.header(comments, len(positions), binary).encode("utf-8"))
            if binary:
                fh.write(np.ascontiguousarray(vertices, dtype="<f8").tobytes())
                faces = np.empty(len(self.faces), dtype=[("count", "u1"), ("index", "<i4", (k,))])
                faces["count"], faces["index"] = k, self.faces
                fh.write(faces.tobytes())
            else:
                text = WriteText(fh)
                write_rows(text, "%.17g %.17g %.17g %.17g %.17g %.17g\n", vertices)
                write_rows(text, f"{k}" + " %d" * k + "\n", self.faces)


class WriteText:
    """A binary file that write_rows can write text to."""

    def __init__(self, fh):
        self.fh = fh

    def write(self, text):
        self.fh.write(text.encode("ascii"))


class VtuFrame:
    """VTU through meshio (binary, zlib): the faces as quad or triangle cells; point data velocity,
    normal, mass, pinned and the per-step rank, implicit, kappa the file stores; cell data strain
    (the mean strain of the structural springs along each face's edges, as render colours it)."""

    def __init__(self, results):
        try:
            import meshio  # noqa: F401  (only VTU needs it: say so before the first file)
        except ImportError:
            raise ExportError("format", "vtu", "VTU is written through the Python package meshio, which is not installed: "
                                               "build/venv/bin/python -m pip install meshio") from None

        from .render import FaceStrain

        mesh = results.mesh
        self.results, self.faces, self.strain = results, mesh.faces, FaceStrain(mesh)
        pinned = np.zeros(mesh.particles, dtype=np.int32)
        pinned[mesh.pinned] = 1
        self.static = {"mass": mesh.mass, "pinned": pinned}
        self.fields = [name for name in ("rank", "implicit", "kappa") if results.has_step_field(name)]

    def __call__(self, path, step, positions, comments, binary):
        import meshio

        point_data = {"velocity": self.results.velocities(step), "normal": vertex_normals(positions, self.faces), **self.static}
        point_data.update({name: self.results.step_field(name, step) for name in self.fields})
        mesh = meshio.Mesh(positions, [(CELL_TYPE[self.faces.shape[1]], self.faces)], point_data=point_data,
                           cell_data={"strain": [self.strain(positions)]})
        meshio.write(path, mesh, file_format="vtu")


FRAME_WRITERS = {"obj": ObjFrame, "ply": PlyFrame, "vtu": VtuFrame}


def write_collection(path, results, steps, files):
    """The .pvd file listing the VTU files with their times, which ParaView opens as one time
    series; written last, so that it exists only when every file it names does."""
    directory = os.path.dirname(os.path.abspath(path))
    rows = [f'    <DataSet timestep="{results.time(step)!r}" group="" part="0" '
            f'file={quoteattr(os.path.relpath(os.path.abspath(name), directory))}/>\n' for step, name in zip(steps, files)]
    with replacing(path) as temporary, open(temporary, "w", encoding="utf-8") as fh:
        fh.write('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
                 '  <Collection>\n' + "".join(rows) + '  </Collection>\n</VTKFile>\n')
    return path
