"""hycloth.Cloth: the C library's cloth, stepped from Python.

Collective: every rank of the cloth's communicator makes the same calls in the same order, as
with any PETSc object. PETSc starts when petsc4py is imported (call petsc4py.init(sys.argv)
first to give it command-line options).

Every public function of the C API (src/hycloth.h) has its counterpart here, listed in C_API;
the few that have none say why in C_API_NOT_WRAPPED (tests/test_python_api.py reads both)."""
from __future__ import annotations

import os
import warnings
from typing import Any, Callable, Mapping, Optional, Sequence, Union

import numpy as np
from petsc4py import PETSc

from . import _bindings
from .options import ScopedOptions

Error = _bindings.Error

# ClothSpringFamily, in its C order (set_springs takes the names or their indices)
SPRING_FAMILIES = ("structural", "shear", "bending")

# the C function -> its Python counterpart: "Cloth.<method or property>" or a function of this module
C_API = {
    "ClothCheckSceneFiles": "check_scene_file",
    "ClothCheckSceneKeys": "Cloth.check_scene_keys",
    "ClothCreate": "Cloth.__init__",
    "ClothSetFromOptions": "Cloth.set_from_options",
    "ClothSetUp": "Cloth.set_up",
    "ClothStep": "Cloth.step",
    "ClothRun": "Cloth.run",
    "ClothView": "Cloth.view",
    "ClothDestroy": "Cloth.destroy",
    "ClothSetParticles": "Cloth.set_particles",
    "ClothSetSprings": "Cloth.set_springs",
    "ClothSetPinned": "Cloth.set_pinned",
    "ClothSetFaces": "Cloth.set_faces",
    "ClothSetType": "Cloth.set_type",
    "ClothGetType": "Cloth.integrator",
    "ClothSetTimeStep": "Cloth.set_time_step",
    "ClothGetTimeStep": "Cloth.time_step",
    "ClothSetSteps": "Cloth.set_steps",
    "ClothGetSteps": "Cloth.requested_steps",
    "ClothGetTime": "Cloth.time",
    "ClothGetStats": "Cloth.stats",
    "ClothGetCounts": "Cloth.spring_counts",
    "ClothGetKSP": "Cloth.ksp",
    "ClothGetMatrix": "Cloth.matrix",
    "ClothGetPositions": "Cloth.positions",
    "ClothRestorePositions": "Cloth.positions",
    "ClothGetVelocities": "Cloth.velocities",
    "ClothRestoreVelocities": "Cloth.velocities",
    "ClothGetNaturalPositions": "Cloth.get_positions",
    "ClothGetNaturalVelocities": "Cloth.get_velocities",
    "ClothSetOptionsPrefix": "Cloth.__init__",
    "ClothGetOptionsPrefix": "Cloth.options_prefix",
    "ClothAddForce": "Cloth.add_force",
    "ClothGetMasses": "Cloth.masses",
}

# the C functions with no Python counterpart, and why
C_API_NOT_WRAPPED = {
    "ClothInitializePackage": "called by ClothCreate (so by Cloth()) the first time; nothing to call from Python",
    "ClothFinalizePackage": "registered with PetscRegisterFinalize by ClothInitializePackage: PETSc calls it at PetscFinalize (petsc4py's, at exit)",
    "ClothRegister": "takes a C function that fills the integrator's ops table: an integrator is written in C, and registered from C",
    "ClothAppendOptionsPrefix": "Cloth(prefix=...) gives the whole prefix before the options are read and put under it; "
                                "appending to it afterwards would leave the Cloth's options under the old one",
}

# meshio's cell types: the faces of a cloth, and those a surface mesh may carry beside them
FACE_CELLS = {"triangle": 3, "quad": 4}
IGNORED_CELLS = ("vertex", "line")


def mesh_faces(mesh: Any) -> tuple:
    """(vertices (nv, 3), faces (nf, 4) with -1 as a triangle's fourth) of a meshio.Mesh's points
    and triangle and quad cells, for set_faces; vertex and line cells are left out; ValueError
    for any other cell type, or for a mesh without points or faces."""
    points = np.asarray(getattr(mesh, "points", None), dtype=float)
    if points.ndim != 2 or points.shape[0] == 0 or points.shape[1] not in (2, 3):
        raise ValueError(f"from_mesh: the mesh's points must be an (n, 2) or (n, 3) array, not {points.shape} "
                         "(give a meshio.Mesh, e.g. meshio.read(path))")
    if points.shape[1] == 2:
        points = np.hstack([points, np.zeros((points.shape[0], 1))])
    blocks = []
    for block in getattr(mesh, "cells", []):
        kind, data = block.type, np.asarray(block.data)
        if kind in IGNORED_CELLS:
            continue
        if kind not in FACE_CELLS:
            raise ValueError(f"from_mesh: cells of type '{kind}' ({len(data)} of them) are not faces of a cloth: "
                             "give triangle and quad cells (vertex and line cells are left out)")
        faces = np.full((len(data), 4), -1, dtype=PETSc.IntType)
        faces[:, :FACE_CELLS[kind]] = data
        blocks.append(faces)
    if not blocks:
        raise ValueError(f"from_mesh: the mesh has no triangle or quad cells (its cells: "
                         f"{', '.join(b.type for b in getattr(mesh, 'cells', [])) or 'none'})")
    return points, np.vstack(blocks)


ForceCallback = Callable[[float, PETSc.Vec, PETSc.Vec, PETSc.Vec], Any]


def check_scene_file(path: Union[str, os.PathLike], comm: Optional[Any] = None) -> bool:
    """True on every rank if the YAML scene file opens and parses on rank 0; else False, after rank
    0 has printed why (file, line, problem) on stderr (ClothCheckSceneFiles). Collective."""
    return _bindings.check_scene_file(path, comm)


class Cloth:
    """A mass-spring cloth of the hycloth library.

    comm: an mpi4py or petsc4py communicator (default COMM_WORLD).
    options: a dict of options, named as on the command line ({'hc_nx': 64, 'ksp_type': 'cg'};
    the leading dash is optional; a value of None is a bare flag; 'options_file_yaml': a scene
    file, overridden by the keys after it). They stay in PETSc's options database until
    destroy(), then any values they replaced are put back (docs/python.md).
    prefix: an options prefix ('left_'): the options go in under it (-left_hc_nx) and the cloth,
    its KSPs and its matrix read them there (ClothSetOptionsPrefix), so Cloths alive at the same
    time with different prefixes never share an option. None: no prefix, as the executable.

    The options are read at once (ClothSetFromOptions); set_up() builds the mesh, the partition
    and the solver, and runs by itself at the first step or when the solver is asked for."""

    def __init__(self, comm: Optional[Any] = None, options: Optional[Mapping[str, Any]] = None, prefix: Optional[str] = None):
        self.comm = PETSc.COMM_WORLD if comm is None else comm
        self._handle = _bindings.ClothHandle()
        # the petsc4py objects handed out, one each, so that `cloth.ksp is cloth.ksp`; each holds a
        # PETSc reference of its own (_bindings.hand_out), so one the caller keeps stays valid
        # after destroy(), which only drops these
        self._ksp = self._x = self._v = self._matrix = None
        self._input_range = None
        self._setting_up = False
        self._options = ScopedOptions(options, self.comm, prefix)
        try:
            self._handle.create(self.comm)
            if self._options.prefix:
                self._handle.set_options_prefix(self._options.prefix)
            self._handle.set_from_options()
        except BaseException:
            self.destroy()
            raise

    def set_from_options(self) -> None:
        """Reads the options again (ClothSetFromOptions): the Cloth's own and any set since in
        PETSc's database (under its prefix). Before set_up(); Cloth() has read them once."""
        self._handle.set_from_options()

    # -- the mesh of the caller's, instead of the -hc_nx x -hc_ny grid (before set_up)

    def set_particles(self, positions: Any, masses: Any) -> None:
        """The cloth's particles instead of the grid (ClothSetParticles): positions an (n, 3)
        array of rest positions (m), masses (kg) n values or one for all. Rest lengths come from
        the positions; the initial state is them (scaled by -hc_initial_stretch), at rest. The
        default pins are the grid's corners, so a given mesh has none until set_pinned() (or
        -hc_pin_indices). The same arrays on every rank; before set_up()."""
        x = np.ascontiguousarray(positions, dtype=PETSc.RealType)
        if x.ndim != 2 or x.shape[1] != 3:
            raise ValueError(f"set_particles: positions must be an (n, 3) array, not of shape {x.shape}")
        m = np.ascontiguousarray(np.broadcast_to(np.asarray(masses, dtype=PETSc.RealType), (x.shape[0],)))
        self._handle.set_particles(x.reshape(-1), m)

    def set_springs(self, ends: Any, families: Any) -> None:
        """The springs (ClothSetSprings): ends an (ns, 2) array of particle indices, families ns
        names ('structural', 'shear', 'bending') or their indices 0, 1, 2 (one name or index:
        all). Stiffness and damping come from each family's options (-hc_ks, -hc_kshear, ...).
        After set_particles(); the same arrays on every rank."""
        e = np.ascontiguousarray(ends, dtype=PETSc.IntType)
        if e.ndim != 2 or e.shape[1] != 2:
            raise ValueError(f"set_springs: ends must be an (ns, 2) array, not of shape {e.shape}")
        names = [families] if isinstance(families, (str, int, np.integer)) else list(families)
        codes = []
        for f in names:
            if isinstance(f, str):
                if f not in SPRING_FAMILIES:
                    raise ValueError(f"set_springs: unknown spring family {f!r}: use one of {', '.join(SPRING_FAMILIES)}")
                codes.append(SPRING_FAMILIES.index(f))
            elif int(f) in range(len(SPRING_FAMILIES)) and int(f) == f:
                codes.append(int(f))
            else:
                raise ValueError(f"set_springs: spring family {f!r} is not 0, 1 or 2 ({', '.join(SPRING_FAMILIES)})")
        fam = np.ascontiguousarray(np.broadcast_to(np.asarray(codes, dtype=PETSc.IntType), (e.shape[0],)))
        self._handle.set_springs(e.reshape(-1), fam)

    def set_faces(self, vertices: Any, faces: Any) -> None:
        """The cloth from a mesh of triangles and quads instead of the grid (ClothSetFaces), made
        as a -hc_mesh file is (docs/meshes.md): vertices an (nv, 3) array of rest positions (m),
        faces an (nf, 4) array of vertex indices from 0 (-1 as the fourth of a triangle) or an
        (nf, 3) array of triangles. Springs, masses (-hc_density, -hc_mass), display faces and the
        mesh's checks come from the faces; no named pins (set_pinned, -hc_pin_indices). The options
        are read again after it (a mesh reads -hc_mesh_merge_tolerance). The same arrays on every
        rank; before set_up()."""
        x = np.ascontiguousarray(vertices, dtype=PETSc.RealType)
        if x.ndim != 2 or x.shape[1] != 3:
            raise ValueError(f"set_faces: vertices must be an (nv, 3) array, not of shape {x.shape}")
        f = np.asarray(faces, dtype=PETSc.IntType)
        if f.ndim != 2 or f.shape[1] not in (3, 4):
            raise ValueError(f"set_faces: faces must be an (nf, 4) or (nf, 3) array of vertex indices, not of shape {f.shape}")
        if f.shape[1] == 3:
            f = np.hstack([f, np.full((f.shape[0], 1), -1, dtype=PETSc.IntType)])
        self._handle.set_faces(x.reshape(-1), np.ascontiguousarray(f).reshape(-1))
        self._handle.set_from_options()

    @classmethod
    def from_mesh(cls, mesh: Any, comm: Optional[Any] = None, options: Optional[Mapping[str, Any]] = None,
                  prefix: Optional[str] = None) -> "Cloth":
        """A Cloth of a meshio.Mesh, so of anything meshio reads (Gmsh, VTK, PLY, STL, Abaqus, ...:
        meshio.read(path)), through set_faces: its points (2-D points get z = 0) and its triangle
        and quad cells, in the order meshio gives them, with the checks of a -hc_mesh file. Vertex
        and line cells are left out (Gmsh's points and boundary curves); any other cell (a
        tetrahedron, a second-order triangle) is refused by name. Particle p is meshio's point p.
        comm, options, prefix: as Cloth(); the same mesh on every rank."""
        vertices, faces = mesh_faces(mesh)
        cloth = cls(comm, options, prefix)
        try:
            cloth.set_faces(vertices, faces)
        except BaseException:
            cloth.destroy()
            raise
        return cloth

    def set_pinned(self, indices: Sequence[int]) -> None:
        """The pinned particles by input index (ClothSetPinned; as -hc_pin_indices), in addition
        to -hc_pins' named ones. Before set_up()."""
        self._handle.set_pinned(np.ascontiguousarray(np.atleast_1d(np.asarray(indices, dtype=PETSc.IntType)).reshape(-1)))

    # -- the integrator and the step

    def set_type(self, integrator: str) -> None:
        """Chooses the integrator ('hybrid', 'implicit', 'explicit', 'rk4', 'bdf2', 'hybrid_bdf2';
        ClothSetType), then reads the options again so that its own defaults and options apply
        (an hc_integrator option given still wins, as in PETSc). Before set_up()."""
        self._handle.set_type(integrator)
        self._handle.set_from_options()

    def set_time_step(self, dt: float) -> None:
        """The time step h in seconds (ClothSetTimeStep; as -hc_dt). An hc_dt option wins when
        the options are read again (set_from_options, set_type)."""
        self._handle.set_time_step(float(dt))

    @property
    def time_step(self) -> float:
        """The time step h in seconds (ClothGetTimeStep)."""
        return self._handle.time_step()

    def set_steps(self, steps: int) -> None:
        """The -hc_steps total that run() goes to (ClothSetSteps)."""
        if int(steps) != steps or steps < 1:
            raise ValueError(f"set_steps: steps must be a positive whole number, not {steps!r}")
        self._handle.set_steps(int(steps))

    @property
    def options_prefix(self) -> Optional[str]:
        """The options prefix the cloth reads its options under (None: none; ClothGetOptionsPrefix)."""
        return self._handle.options_prefix()

    def add_force(self, force: ForceCallback) -> None:
        """Adds force(t, X, V, F) to every force evaluation of every integrator (ClothAddForce): X
        and V are copies of this rank's positions and velocities, F starts at zero and the
        callback adds its force (N) to it, all petsc4py Vecs of block size 3 in the partition's
        order (that of `positions` and `masses`), valid during the call only. It is called on
        every rank at once (collective), once per force evaluation (each stage of rk4, and the
        implicit integrators' explicit part): slow, a Python call each time, for experiments.
        It has no Jacobian: in an implicit system it is explicit, on the right-hand side only,
        like the wind. Its work counts in the stats' external_work, so the total-energy check
        allows for it. An exception it raises comes out of step() or run() as itself (on the
        other ranks as hycloth.Error: the evaluation fails on every rank)."""
        if not callable(force):
            raise TypeError(f"add_force: the force must be callable as force(t, X, V, F), not {force!r}")
        self._handle.add_force(force)

    def check_scene_keys(self) -> None:
        """Checks the scene files of this Cloth's options (options_file_yaml) after set_up: every
        hc_ key is an option the cloth knows and used (ClothCheckSceneKeys), or hycloth.Error
        names the file, the key and the nearest known option. With a prefix, a key is checked as
        the prefixed option the Cloth put into the database ('unknown or unused', without the
        line: the library's check reads names without a prefix)."""
        self.set_up()
        prefix = self._options.prefix
        if not prefix:
            self._handle.check_scene_keys(self._options.scenes)
            return
        for path in self._options.scenes:
            for name, _ in _bindings.read_yaml_options(path, self.comm):
                if name.startswith("hc_") and not self._handle.option_used(prefix + name):
                    raise Error(95, f"-options_file_yaml {path}: key '{name}' (given as -{prefix}{name}) is unknown, or not used by this "
                                    f"cloth (an option of an effect missing from hc_effects, or of a mesh it does not have?)")

    # -- life cycle

    def set_up(self) -> None:
        """Builds the mesh, the partition and the solver (once; later calls do nothing)."""
        if self._setting_up:
            return  # a force callback (add_force) is called during set-up: the set-up is under way
        self._setting_up = True
        try:
            self._handle.set_up()
        finally:
            self._setting_up = False

    def step(self) -> None:
        """One time step. Writes no output file (run() does)."""
        self.set_up()  # here, not inside ClothStep: a force callback may ask the Cloth things during it
        self._handle.step()

    def run(self, steps: Optional[int] = None) -> None:
        """Runs `steps` more steps, or by default up to the -hc_steps total, as the executable
        does: -hc_output is written (created afresh by each run(), starting at the step the
        cloth is at), -hc_monitor prints, unused options are reported."""
        self.set_up()
        current = self.step_number
        if steps is None:
            if current >= self.requested_steps:
                raise ValueError(f"the cloth is at step {current}, the -hc_steps total is "
                                 f"{self.requested_steps}: say how many more, run(steps)")
        else:
            if int(steps) != steps or steps < 1:
                raise ValueError(f"run(steps): steps must be a positive whole number, not {steps!r}")
            self._handle.set_steps(current + int(steps))
        self._handle.run()

    def destroy(self) -> None:
        """Destroys the C cloth and takes the Cloth's options out of the database. Collective;
        a second call does nothing. A KSP, Mat or Vec handed out and still held stays a valid
        PETSc object (it holds its own reference; the cloth no longer uses it) until it is
        destroyed or collected. Every other method then raises RuntimeError. Call it (or use
        `with Cloth(...) as cloth:`): petsc4py defers collection."""
        self._ksp = self._x = self._v = self._matrix = None
        if self._handle.alive:
            self._handle.destroy()
        if getattr(self, "_options", None) is not None:
            self._options.restore()
            self._options = None
        PETSc.garbage_cleanup(self.comm)

    def __del__(self):
        # destroying here could deadlock (collective, in whatever order ranks collect): only say so
        handle = getattr(self, "_handle", None)
        if handle is not None and handle.alive:
            warnings.warn("a hycloth.Cloth was collected without destroy(); its PETSc objects stay "
                          "allocated until exit (call destroy(), or use `with hycloth.Cloth(...) as cloth:`)",
                          ResourceWarning, stacklevel=2)

    def __enter__(self) -> "Cloth":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.destroy()

    def view(self) -> None:
        """Prints the set-up: sizes, materials, effects, the KSP (ClothView)."""
        self._handle.view()

    # -- where the run is

    @property
    def time(self) -> float:
        """The simulated time in seconds (ClothGetTime)."""
        return self._handle.time()[0]

    @property
    def step_number(self) -> int:
        """The steps taken (ClothGetTime)."""
        return self._handle.time()[1]

    @property
    def requested_steps(self) -> int:
        """The -hc_steps total that run() goes to (ClothGetSteps; set_steps sets it)."""
        return self._handle.get_steps()

    @property
    def integrator(self) -> str:
        """The integrator's name (ClothGetType); assigning it calls set_type."""
        return self._handle.integrator()

    @integrator.setter
    def integrator(self, name: str) -> None:
        self.set_type(name)

    @property
    def particles(self) -> int:
        """Particles of the whole cloth (ClothGetCounts)."""
        self.set_up()
        return self._handle.counts()[0]

    @property
    def spring_counts(self) -> dict:
        """{'structural': n, 'shear': n, 'bending': n} over the whole cloth (ClothGetCounts)."""
        self.set_up()
        return dict(zip(SPRING_FAMILIES, self._handle.counts()[1]))

    def stats(self) -> dict:
        """This step's report, the /stats row of the output file: step, time, kinetic_energy,
        potential_energy, implicit_particles, subregions, ksp_iterations, ksp_residual,
        ksp_reason, wall_seconds, ..."""
        return self._handle.stats()

    # -- the solver, as petsc4py objects of the library's own

    @property
    def ksp(self) -> Optional[PETSc.KSP]:
        """The implicit system's KSP (None for the explicit and rk4 integrators). The same
        object for the whole run: a type, PC (also a Python PC) or monitor set on it is used
        from the next step on. Sets the cloth up if it is not yet."""
        self.set_up()
        if self._ksp is None:
            self._ksp = self._handle.ksp()
        return self._ksp

    @property
    def matrix(self) -> Optional[PETSc.Mat]:
        """This step's system matrix (None before a step has put springs in it). A new Mat
        whenever its pattern changes (-hc_system_pattern: with exact, whenever the set of implicit
        springs changes), so ask for it afresh each time: an old one
        kept stays valid, the old system, no longer the cloth's."""
        current = self._handle.matrix()
        if current is None:
            self._matrix = None
        elif self._matrix is None or self._matrix.handle != current.handle:
            self._matrix = current  # (the old one held keeps its address from being reused)
        else:
            current.destroy()  # a second reference to the one already handed out
        return self._matrix

    # -- the state

    @property
    def positions(self) -> PETSc.Vec:
        """Positions of this rank's particles as a petsc4py Vec (block size 3, partition order),
        the library's own: no copy; a change is seen by the next step."""
        self.set_up()
        if self._x is None:
            self._x = self._handle.positions()
        return self._x

    @property
    def velocities(self) -> PETSc.Vec:
        """Velocities, as `positions`."""
        self.set_up()
        if self._v is None:
            self._v = self._handle.velocities()
        return self._v

    @property
    def masses(self) -> np.ndarray:
        """The masses (kg) of this rank's particles as a NumPy array, in the partition's order
        (that of `positions` and of add_force's Vecs: row l of F.array.reshape(-1, 3) is the
        particle of masses[l]); a copy (ClothGetMasses), asked afresh after a repartition."""
        self.set_up()
        m = self._handle.masses()
        try:
            return m.getArray(readonly=True).copy()
        finally:
            m.destroy()

    def get_positions(self, gather: bool = False) -> Optional[np.ndarray]:
        """Positions as a NumPy (n, 3) array in input particle order (row p is particle p).
        gather=False: this rank's rows, input_range[0] to input_range[1], on every rank.
        gather=True: the whole cloth on rank 0, None on the others."""
        self.set_up()
        return self._natural_array(self._handle.natural_positions(), gather)

    def get_velocities(self, gather: bool = False) -> Optional[np.ndarray]:
        """Velocities, as get_positions."""
        self.set_up()
        return self._natural_array(self._handle.natural_velocities(), gather)

    @property
    def input_range(self) -> tuple:
        """(first, last + 1): the particles, in input order, whose rows get_positions() gives
        this rank."""
        self.set_up()  # (raises once destroyed)
        if self._input_range is None:
            natural = self._handle.natural_positions()
            lo, hi = natural.getOwnershipRange()
            natural.destroy()
            self._input_range = (lo // 3, hi // 3)
        return self._input_range

    def _natural_array(self, natural, gather):
        try:
            if not gather:
                return natural.getArray(readonly=True).reshape(-1, 3).copy()
            scatter, whole = PETSc.Scatter.toZero(natural)
            try:
                scatter.scatter(natural, whole, PETSc.InsertMode.INSERT_VALUES, PETSc.ScatterMode.FORWARD)
                if natural.getComm().getRank() != 0:
                    return None
                return whole.getArray(readonly=True).reshape(-1, 3).copy()
            finally:
                scatter.destroy()
                whole.destroy()
        finally:
            natural.destroy()

    def __repr__(self) -> str:
        if not self._handle.alive:
            return "<hycloth.Cloth (destroyed)>"
        if self._handle.failed is not None:
            return "<hycloth.Cloth (set-up failed)>"
        return f"<hycloth.Cloth {self.integrator}, step {self.step_number}, t = {self.time:g}>"
