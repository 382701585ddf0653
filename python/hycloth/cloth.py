"""hycloth.Cloth: the C library's cloth, stepped from Python.

Collective: every rank of the cloth's communicator makes the same calls in the same order, as
with any PETSc object. PETSc starts when petsc4py is imported (call petsc4py.init(sys.argv)
first to give it command-line options)."""
import warnings

from petsc4py import PETSc

from . import _bindings
from .options import ScopedOptions

Error = _bindings.Error


class Cloth:
    """A mass-spring cloth of the hycloth library.

    comm: an mpi4py or petsc4py communicator (default COMM_WORLD).
    options: a dict of options, named as on the command line ({'hc_nx': 64, 'ksp_type': 'cg'};
    the leading dash is optional; a value of None is a bare flag; 'options_file_yaml': a scene
    file, overridden by the keys after it). They stay in PETSc's options database until
    destroy(), then any values they replaced are put back (docs/python.md).

    The options are read at once (ClothSetFromOptions); set_up() builds the mesh, the partition
    and the solver, and runs by itself at the first step or when the solver is asked for."""

    def __init__(self, comm=None, options=None):
        self.comm = PETSc.COMM_WORLD if comm is None else comm
        self._handle = _bindings.ClothHandle()
        # the petsc4py objects handed out, one each, so that `cloth.ksp is cloth.ksp`; each holds a
        # PETSc reference of its own (_bindings.hand_out), so one the caller keeps stays valid
        # after destroy(), which only drops these
        self._ksp = self._x = self._v = self._matrix = None
        self._input_range = None
        self._options = ScopedOptions(options, self.comm)
        try:
            self._handle.create(self.comm)
            self._handle.set_from_options()
        except BaseException:
            self.destroy()
            raise

    # -- life cycle

    def set_up(self):
        """Builds the mesh, the partition and the solver (once; later calls do nothing)."""
        self._handle.set_up()

    def step(self):
        """One time step. Writes no output file (run() does)."""
        self._handle.step()

    def run(self, steps=None):
        """Runs `steps` more steps, or by default up to the -hc_steps total, as the executable
        does: -hc_output is written (created afresh by each run(), starting at the step the
        cloth is at), -hc_monitor prints, unused options are reported."""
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

    def destroy(self):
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

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.destroy()

    def view(self):
        """Prints the set-up: sizes, materials, effects, the KSP (ClothView)."""
        self._handle.view()

    # -- where the run is

    @property
    def time(self):
        return self._handle.time()[0]

    @property
    def step_number(self):
        return self._handle.time()[1]

    @property
    def requested_steps(self):
        """The -hc_steps total that run() goes to."""
        return self._handle.get_steps()

    @property
    def integrator(self):
        return self._handle.integrator()

    @property
    def particles(self):
        self.set_up()
        return self._handle.counts()[0]

    @property
    def spring_counts(self):
        """{'structural': n, 'shear': n, 'bending': n} over the whole cloth."""
        self.set_up()
        return dict(zip(("structural", "shear", "bending"), self._handle.counts()[1]))

    def stats(self):
        """This step's report, the /stats row of the output file: step, time, kinetic_energy,
        potential_energy, implicit_particles, subregions, ksp_iterations, ksp_residual,
        ksp_reason, wall_seconds, ..."""
        return self._handle.stats()

    # -- the solver, as petsc4py objects of the library's own

    @property
    def ksp(self):
        """The implicit system's KSP (None for the explicit and rk4 integrators). The same
        object for the whole run: a type, PC (also a Python PC) or monitor set on it is used
        from the next step on. Sets the cloth up if it is not yet."""
        self.set_up()
        if self._ksp is None:
            self._ksp = self._handle.ksp()
        return self._ksp

    @property
    def matrix(self):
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
    def positions(self):
        """Positions of this rank's particles as a petsc4py Vec (block size 3, partition order),
        the library's own: no copy; a change is seen by the next step."""
        self.set_up()
        if self._x is None:
            self._x = self._handle.positions()
        return self._x

    @property
    def velocities(self):
        """Velocities, as `positions`."""
        self.set_up()
        if self._v is None:
            self._v = self._handle.velocities()
        return self._v

    def get_positions(self, gather=False):
        """Positions as a NumPy (n, 3) array in input particle order (row p is particle p).
        gather=False: this rank's rows, input_range[0] to input_range[1], on every rank.
        gather=True: the whole cloth on rank 0, None on the others."""
        self.set_up()
        return self._natural_array(self._handle.natural_positions(), gather)

    def get_velocities(self, gather=False):
        """Velocities, as get_positions."""
        self.set_up()
        return self._natural_array(self._handle.natural_velocities(), gather)

    @property
    def input_range(self):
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

    def __repr__(self):
        if not self._handle.alive:
            return "<hycloth.Cloth (destroyed)>"
        if self._handle.failed is not None:
            return "<hycloth.Cloth (set-up failed)>"
        return f"<hycloth.Cloth {self.integrator}, step {self.step_number}, t = {self.time:g}>"
