"""hycloth.open: a run's HDF5 output read with h5py, no MPI or PETSc needed (docs/output.md).

Every array is in input particle order, as the file stores it. The file stays open while the
Results object lives (steps are read when asked for): close() it, or use `with`.

A damaged file gives ResultsError naming the file and what could not be read, never h5py's own
errors: every dataset is checked against its checksum (attribute crc32) when it is read, and
verify() reads them all."""
import contextlib
import functools
import os
import re
import zlib

import h5py
import numpy as np

FORMAT = "hycloth 1"
FAMILIES = ("structural", "shear", "bending")
MESH_DATASETS = ("rest_position", "mass", "springs", "spring_family", "pinned")
# the display faces: quads for a grid or an all-quad mesh file, triangles for any other mesh
FACE_DATASETS = {"quads": 4, "triangles": 3}
ROOT_ATTRIBUTES = ("complete", "particles", "integrator", "dt", "steps", "output_every", "ranks", "options")
# every dataset's attribute: zlib's CRC-32 of its data as stored (docs/output.md); the root
# attribute checksum names it in files that have them (hycloth wrote none before)
CHECKSUM = "crc32"
# what h5py raises on a damaged file: OSError for HDF5's own errors (a checksum of its metadata,
# a bad address, a truncated read), RuntimeError, KeyError and ValueError for objects it cannot
# open or decode, TypeError for a datatype it cannot map
HDF5_ERRORS = (OSError, RuntimeError, KeyError, ValueError, TypeError, IndexError)


class ResultsError(ValueError):
    """A file that is not hycloth output, or is truncated, damaged or incomplete."""


@contextlib.contextmanager
def reading(path, what):
    """HDF5 errors inside become a ResultsError saying the file is damaged and what could not be
    read; a ResultsError passes as it is."""
    try:
        yield
    except ResultsError:
        raise
    except HDF5_ERRORS as e:
        detail = str(e).strip() or type(e).__name__
        raise ResultsError(f"{path} is damaged: cannot read {what} ({detail})") from None


def guarded(what):
    """A Results method or property whose HDF5 errors become ResultsError naming the file and
    `what` it was reading."""
    def wrap(method):
        @functools.wraps(method)
        def inner(self, *args, **kwargs):
            with reading(self.path, what):
                return method(self, *args, **kwargs)
        return inner
    return wrap


def read_checked(path, dataset):
    """A dataset's data, after checking it against its checksum; ResultsError naming the file and
    the dataset if it cannot be read or does not match. A dataset without one (a file from
    before checksums, or a dataset another tool added) is read as it is: HDF5 checksums the
    object headers, so damage cannot remove the attribute without HDF5 noticing."""
    with reading(path, f"the dataset {dataset.name}"):
        name = dataset.name
        data = dataset[()]
        stored = dataset.attrs.get(CHECKSUM)
    if stored is not None and zlib.crc32(np.ascontiguousarray(data)) != int(stored):
        raise ResultsError(f"{path} is damaged: the data of {name} does not match its checksum "
                           f"(attribute {CHECKSUM}); the file cannot be trusted")
    return data


def open(path, allow_incomplete=False):
    """The output file of a hycloth run as a Results object.

    A file whose run did not finish (root attribute complete = 0: it failed, or was killed, or
    is still running) is refused unless allow_incomplete=True; it then holds the steps written
    before it stopped."""
    return Results(path, allow_incomplete)


def text(value):
    """An HDF5 string attribute as str (h5py gives fixed-length strings as bytes)."""
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value[()]
    return value.decode() if isinstance(value, bytes) else str(value)


def attribute_value(value):
    """An attribute as plain Python: str for strings, int or float for scalars, else as is."""
    if isinstance(value, (bytes, str)):
        return text(value)
    if isinstance(value, np.generic):
        return value.item()
    return value


def parse_options(options_text):
    """PETSc's "-name value -flag ..." listing as {name: value or None}. A token starting with a
    dash and a letter is a name; anything else (0,0,-9.81 or -1.5) is the value before it."""
    options, name = {}, None
    for token in options_text.split():
        if re.match(r"-[A-Za-z_]", token):
            name = token[1:]
            options[name] = None
        elif name is not None:
            options[name] = token if options[name] is None else f"{options[name]} {token}"
    return options


class Mesh:
    """The cloth as set up: rest_position (np, 3), mass (np), springs (ns, 2) with
    spring_family (ns; 0 structural, 1 shear, 2 bending), faces (nf, face_size: 4 for /mesh/quads,
    3 for /mesh/triangles), pinned (indices). quads is faces when they are quads."""

    def __init__(self, group, read=lambda dataset: dataset[()]):
        for name in MESH_DATASETS:
            setattr(self, name, read(group[name]))
        self.springs = self.springs.reshape(-1, 2)
        self.pinned = self.pinned.reshape(-1)
        name = next(name for name in FACE_DATASETS if name in group)
        self.face_size = FACE_DATASETS[name]
        self.faces = read(group[name]).reshape(-1, self.face_size)

    @property
    def quads(self):
        """The display faces of a quad mesh (nq, 4); a triangle mesh has none: use faces."""
        if self.face_size != 4:
            raise AttributeError(f"this mesh's display faces are triangles, not quads: use mesh.faces ({len(self.faces)}, 3)")
        return self.faces

    @property
    def face_kind(self):
        """'quads' or 'triangles', as the file names its dataset."""
        return "quads" if self.face_size == 4 else "triangles"

    @property
    def particles(self):
        return len(self.mass)

    def springs_of(self, family):
        """The springs (pairs of particles) of one family, by name or number."""
        number = FAMILIES.index(family) if isinstance(family, str) else int(family)
        return self.springs[self.spring_family == number]

    def rest_lengths(self):
        a, b = self.springs[:, 0], self.springs[:, 1]
        return np.linalg.norm(self.rest_position[a] - self.rest_position[b], axis=1)


class Results:
    """One output file. See hycloth.open."""

    def __init__(self, path, allow_incomplete=False):
        self.path = os.fspath(path)
        self._file = open_hycloth_file(self.path)
        try:
            with reading(self.path, "its root attributes"):
                self.checksummed = "checksum" in self._file.attrs and text(self._file.attrs["checksum"]) == CHECKSUM
            self._check(allow_incomplete)
            with reading(self.path, "/mesh"):
                self.mesh = Mesh(self._file["mesh"], self._read)
            self._check_indices()
        except BaseException:
            self._file.close()
            raise

    def _check_indices(self):
        """Every particle index of /mesh names a particle: what a file without checksums can
        still be checked for, so that its damage is a ResultsError, not an IndexError later."""
        n = len(self.mesh.mass)
        for name, index in (("springs", self.mesh.springs), ("spring_family", self.mesh.spring_family),
                            (self.mesh.face_kind, self.mesh.faces), ("pinned", self.mesh.pinned)):
            top = 3 if name == "spring_family" else n
            if index.size and (index.min() < 0 or index.max() >= top):
                raise ResultsError(f"{self.path} is damaged: /mesh/{name} holds values outside 0 to {top - 1}")

    def _read(self, dataset):
        """A dataset's data, checked against its checksum."""
        return read_checked(self.path, dataset)

    def verify(self):
        """Reads every dataset and attribute of the file, checking each dataset against its
        checksum; ResultsError naming the first that cannot be read or does not match. Returns
        the number of datasets read. (Files written before hycloth stored checksums have none:
        only what HDF5 itself notices is found.)"""
        found = []
        with reading(self.path, "its list of groups and datasets"):
            self._file.visititems(lambda name, item: found.append(name))
        count = 0
        for name in ["/"] + found:
            with reading(self.path, name):
                item = self._file[name]
                for key in item.attrs:
                    item.attrs[key]
            if isinstance(item, h5py.Dataset):
                self._read(item)
                count += 1
        return count

    @guarded("the file's groups and datasets")
    def _check(self, allow_incomplete):
        f, path = self._file, self.path
        missing = [name for name in ROOT_ATTRIBUTES if name not in f.attrs]
        missing += [f"/mesh/{name}" for name in MESH_DATASETS if f"mesh/{name}" not in f]
        if not any(f"mesh/{name}" in f for name in FACE_DATASETS):
            missing.append("/mesh/quads (or /mesh/triangles)")
        missing += [name for name in ("/steps", "/stats") if name not in f]
        if missing:
            raise ResultsError(f"{path} is incomplete or damaged hycloth output: it has no {', '.join(missing)}")
        if not len(f["steps"]):
            raise ResultsError(f"{path} is incomplete: it holds no step (the run stopped before its first output)")
        np_ = int(f.attrs["particles"])
        for name in ("rest_position", "mass"):
            if f["mesh"][name].shape[0] != np_:
                raise ResultsError(f"{path}: /mesh/{name} has {f['mesh'][name].shape[0]} rows, not the file's {np_} particles")
        for name, group in f["steps"].items():
            for field in ("position", "velocity"):
                if field not in group:
                    raise ResultsError(f"{path} is incomplete or damaged: /steps/{name} has no {field}")
                if group[field].shape != (np_, 3):
                    raise ResultsError(f"{path}: /steps/{name}/{field} has shape {group[field].shape}, not ({np_}, 3)")
        if not self.complete and not allow_incomplete:
            raise ResultsError(
                f"{path} is incomplete: its run did not finish (root attribute complete = 0; it stopped "
                f"early, or is still running). It holds steps {self.steps[0]} to {self.steps[-1]}; "
                f"hycloth.open(path, allow_incomplete=True) reads them.")

    # -- the run

    @property
    @guarded("its root attributes")
    def attrs(self):
        """Every root attribute, strings as str."""
        return {name: attribute_value(value) for name, value in self._file.attrs.items()}

    @property
    @guarded("the root attribute complete")
    def complete(self):
        return bool(self._file.attrs["complete"])

    @property
    @guarded("the root attribute particles")
    def particles(self):
        return int(self._file.attrs["particles"])

    @property
    @guarded("the root attribute integrator")
    def integrator(self):
        return text(self._file.attrs["integrator"])

    @property
    @guarded("the root attribute dt")
    def dt(self):
        return float(self._file.attrs["dt"])

    @property
    @guarded("the root attribute steps")
    def requested_steps(self):
        """-hc_steps of the run (the last output step, if it finished)."""
        return int(self._file.attrs["steps"])

    @property
    @guarded("the root attribute ranks")
    def ranks(self):
        return int(self._file.attrs["ranks"])

    @property
    @guarded("the root attribute settings")
    def settings(self):
        """The value of every option the run read, {name without dash: value text}, defaults
        included ({} for a file from before they were recorded)."""
        if "settings" not in self._file.attrs:
            return {}
        return dict(line.split(" ", 1) for line in text(self._file.attrs["settings"]).splitlines() if " " in line)

    @property
    @guarded("the root attribute resumed")
    def resumed(self):
        """A line per restart into this file: "step S: " and what it changed that may change."""
        if "resumed" not in self._file.attrs:
            return []
        return text(self._file.attrs["resumed"]).splitlines()

    @property
    @guarded("the root attribute options")
    def options_text(self):
        """The options of the run as PETSc listed them."""
        return text(self._file.attrs["options"])

    @property
    def options(self):
        """The options of the run, {name without dash: value, or None for a bare flag}."""
        return parse_options(self.options_text)

    @property
    @guarded("the root attributes initial_*_energy")
    def initial_energies(self):
        """(kinetic, potential) of the initial state."""
        a = self._file.attrs
        return float(a.get("initial_kinetic_energy", np.nan)), float(a.get("initial_potential_energy", np.nan))

    # -- steps

    @property
    @guarded("the list of /steps")
    def steps(self):
        """The output steps, in order (0 is the initial state)."""
        return np.array(sorted(int(name) for name in self._file["steps"]))

    @property
    @guarded("the times of /steps")
    def times(self):
        return np.array([float(self._group(k).attrs["time"]) for k in self.steps])

    @guarded("/steps")
    def _group(self, step):
        name = f"{int(step):06d}"
        if name not in self._file["steps"]:
            steps = self.steps
            listed = ", ".join(map(str, steps)) if len(steps) <= 12 else \
                f"{', '.join(map(str, steps[:5]))}, ..., {', '.join(map(str, steps[-5:]))}"
            raise ResultsError(f"{self.path} has no output step {step}; it has steps {listed}")
        return self._file["steps"][name]

    @guarded("the attribute step of an output step")
    def resolve_step(self, step=None):
        """The step number for `step`: None or -1 is the last output step."""
        return int(self.steps[-1]) if step is None or step == -1 else int(self._group(step).attrs["step"])

    @guarded("the attribute time of an output step")
    def time(self, step=None):
        return float(self._group(self.resolve_step(step)).attrs["time"])

    def _step_dataset(self, step, name):
        """The checked data of /steps/NNNNNN/name."""
        group = self._group(self.resolve_step(step))
        with reading(self.path, f"{group.name}/{name}"):
            dataset = group[name]
        return self._read(dataset)

    def positions(self, step=None):
        """(np, 3) positions at an output step (default the last)."""
        return self._step_dataset(step, "position")

    def velocities(self, step=None):
        return self._step_dataset(step, "velocity")

    def all_positions(self):
        """(frames, np, 3): every output step, in the order of `steps`."""
        return np.stack([self.positions(k) for k in self.steps])

    def all_velocities(self):
        return np.stack([self.velocities(k) for k in self.steps])

    @guarded("the datasets of /steps")
    def has_step_field(self, name):
        """Whether every output step stores the per-particle dataset `name` (e.g. rank, implicit)."""
        return all(name in group for group in self._file["steps"].values())

    def step_field(self, name, step=None):
        """A per-particle dataset of an output step beside position and velocity; ResultsError
        naming the dataset if the file does not store it."""
        group = self._group(self.resolve_step(step))
        with reading(self.path, group.name):
            present = name in group
        if not present:
            raise ResultsError(f"{self.path} has no dataset {group.name}/{name}")
        return self._step_dataset(step, name)

    # -- per-step statistics

    @property
    def stats(self):
        """The /stats table, one row per step (1 to N), as a NumPy structured array:
        stats['kinetic_energy'], stats['ksp_iterations'], ... (docs/output.md)."""
        with reading(self.path, "/stats"):
            dataset = self._file["stats"]
        return self._read(dataset)

    # -- the scene

    @property
    @guarded("/colliders")
    def colliders(self):
        """The colliders of the scene, as {name: {attribute or dataset: value}} (empty if the
        file has no /colliders)."""
        if "colliders" not in self._file:
            return {}
        found = {}
        for name, item in self._file["colliders"].items():
            entry = {k: attribute_value(v) for k, v in item.attrs.items()}
            if isinstance(item, h5py.Group):
                entry.update({k: self._read(d) for k, d in item.items() if isinstance(d, h5py.Dataset)})
            else:
                entry["data"] = self._read(item)
            found[name] = entry
        return found

    # -- life

    def close(self):
        with contextlib.suppress(*HDF5_ERRORS):  # a damaged file still closes
            self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @guarded("the summary's values")
    def summary(self):
        """A few lines about the run, as `python -m hycloth info` prints them."""
        counts = np.bincount(self.mesh.spring_family.astype(int), minlength=3)
        stats, steps = self.stats, self.steps
        lines = [
            f"{self.path}: {FORMAT if self.complete else FORMAT + ', INCOMPLETE (the run did not finish)'}",
            f"  {self.particles} particles ({len(self.mesh.pinned)} pinned), {len(self.mesh.faces)} {self.mesh.face_kind}; springs "
            + ", ".join(f"{n} {name}" for n, name in zip(counts, FAMILIES)),
            f"  {self.integrator}, dt {self.dt:g}, {self.requested_steps} steps requested on {self.ranks} rank(s); "
            f"{len(steps)} output steps, {steps[0]} to {steps[-1]} (t = {self.time(steps[-1]):g} s)",
        ]
        if len(stats):
            free = max(1, self.particles - len(self.mesh.pinned))
            e = stats["kinetic_energy"] + stats["potential_energy"]
            lines.append(f"  energy {e[0]:.6e} -> {e[-1]:.6e}; implicit particles up to {100 * stats['implicit_particles'].max() / free:.1f}%; "
                         f"KSP iterations {int(stats['ksp_iterations'].sum())} in all, at most {int(stats['ksp_iterations'].max())}")
            # what the large-step options did, when they did anything (older files lack the columns)
            names, notes = stats.dtype.names, []
            if "newton_iterations" in names and stats["newton_iterations"].max() > 1:
                notes.append(f"Newton iterations up to {int(stats['newton_iterations'].max())} per step")
            if "contacts" in names and stats["contacts"].max() > 0:
                notes.append(f"up to {int(stats['contacts'].max())} particles held on colliders in the solve")
            if "ksp_fallbacks" in names and stats["ksp_fallbacks"].sum() > 0:
                notes.append(f"{int(stats['ksp_fallbacks'].sum())} solves taken on by the CG fallback")
            if "solver" in names and (stats["solver"] > 0).any():
                stagnated = int((stats["solver"] == 2).sum())
                notes.append(f"{int((stats['solver'] > 0).sum())} steps solved by the stiff KSP (-hc_solver)"
                             + (f", {stagnated} of them after the step's own KSP stagnated" if stagnated else ""))
            if notes:
                lines.append("  " + "; ".join(notes))
        lines += [f"  resumed at {line}" for line in self.resumed]
        return "\n".join(lines)

    def __repr__(self):
        return f"<hycloth.Results {self.path}: {self.particles} particles, {len(self.steps)} output steps>"


def open_hycloth_file(path):
    """The h5py File, once it is known to be an HDF5 file that says it is hycloth output."""
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path}: no such file")
    if os.path.isdir(path):
        raise ResultsError(f"{path} is a directory, not a hycloth output file")
    if not h5py.is_hdf5(path):
        what = "an empty file" if os.path.getsize(path) == 0 else "not an HDF5 file"
        raise ResultsError(f"{path} is {what}, so not hycloth output")
    try:
        f = h5py.File(path, "r")
    except HDF5_ERRORS as e:
        raise ResultsError(f"{path} is an HDF5 file that cannot be opened, truncated or damaged: {e}") from None
    try:
        with reading(path, "its root attributes"):
            fmt = text(f.attrs["format"]) if "format" in f.attrs else None
    except ResultsError:
        f.close()
        raise
    if fmt is None or not fmt.startswith("hycloth "):
        f.close()
        raise ResultsError(f"{path} is not hycloth output: it is an HDF5 file without the root attribute format = '{FORMAT}'")
    if fmt != FORMAT:
        f.close()
        raise ResultsError(f"{path} is in format '{fmt}'; this reader knows '{FORMAT}'")
    return f
