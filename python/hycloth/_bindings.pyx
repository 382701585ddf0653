# cython: language_level=3
"""The C library's API, one call each, for hycloth.cloth.Cloth to build on.

PETSc objects the library owns (the state vectors, the KSP, the matrix) come back as petsc4py
objects that hold their own reference (hand_out), so each stays a valid PETSc object as long as
Python holds it, after the cloth is destroyed too: ClothDestroy only drops the cloth's reference.
PETSc itself is started by importing petsc4py: the library never calls PetscInitialize."""

from cpython.exc cimport PyErr_Occurred
from cpython.mem cimport PyMem_Malloc, PyMem_Free
from cpython.ref cimport Py_INCREF, Py_DECREF
from petsc4py.PETSc cimport (MPI_Comm, PetscObject, PetscVec, PetscKSP, PetscMat, PetscViewer,
                             Object, Vec, KSP, Mat, GetComm)
from petsc4py import PETSc

cdef extern from "petsc.h" nogil:
    ctypedef int PetscErrorCode
    ctypedef int PetscInt
    ctypedef double PetscReal
    ctypedef enum PetscBool:
        PETSC_FALSE
        PETSC_TRUE
    ctypedef struct _n_PetscOptions
    ctypedef _n_PetscOptions *PetscOptions
    PetscErrorCode PetscObjectReference(PetscObject)
    PetscErrorCode PetscErrorMessage(int, const char **, char **)
    PetscErrorCode PetscOptionsCreate(PetscOptions *)
    PetscErrorCode PetscOptionsDestroy(PetscOptions *)
    PetscErrorCode PetscOptionsInsertFileYAML(MPI_Comm, PetscOptions, const char *, PetscBool)
    PetscErrorCode PetscOptionsLeftGet(PetscOptions, PetscInt *, char ***, char ***)
    PetscErrorCode PetscOptionsLeftRestore(PetscOptions, PetscInt *, char ***, char ***)
    PetscErrorCode PetscOptionsUsed(PetscOptions, const char *, PetscBool *)

# petsc4py's code for "a Python callback raised": the Python exception is still pending
cdef enum:
    PETSC_ERR_PYTHON = -1

cdef extern from "hycloth.h" nogil:
    ctypedef struct _p_Cloth
    ctypedef _p_Cloth *CCloth "Cloth"
    ctypedef const char *ClothType
    ctypedef enum ClothSpringFamily:
        CLOTH_STRUCTURAL
        CLOTH_SHEAR
        CLOTH_BENDING
    # the Python exception of a force callback stays pending behind PETSC_ERR_PYTHON (as petsc4py's own callbacks)
    ctypedef PetscErrorCode (*ClothForceFunction)(CCloth, PetscReal, PetscVec, PetscVec, PetscVec, void *) except PETSC_ERR_PYTHON
    ctypedef PetscErrorCode (*ClothContextDestroy)(void **)
    ctypedef struct ClothStats:
        PetscInt  step
        PetscReal time
        PetscReal kinetic_energy
        PetscReal potential_energy
        PetscInt  implicit_particles
        PetscInt  subregions
        PetscInt  largest_subregion
        PetscInt  crossing_subregions
        PetscInt  ksp_iterations
        PetscReal ksp_residual
        int       ksp_reason
        PetscInt  newton_iterations
        PetscReal newton_residual
        PetscInt  contacts
        PetscInt  ksp_fallbacks
        PetscInt  solver
        PetscReal solver_estimate
        PetscInt  implicit_rows_min
        PetscInt  implicit_rows_max
        PetscInt  subregions_rank_min
        PetscInt  subregions_rank_max
        PetscInt  stiff_subregions
        PetscReal external_work
        PetscReal rebalance_seconds
        PetscInt  substeps
        PetscInt  rejected_substeps
        PetscInt  integrator_fallbacks
        PetscInt  self_contacts
        PetscInt  self_impacts
        PetscInt  self_frozen
        PetscReal dt_min
        PetscReal dt_max
        PetscReal error_estimate
        PetscReal wall_seconds
    int ClothCheckSceneFiles(MPI_Comm, int, char **)
    PetscErrorCode ClothCheckSceneKeys(CCloth, int, char **)
    PetscErrorCode ClothCreate(MPI_Comm, CCloth *)
    PetscErrorCode ClothSetFromOptions(CCloth)
    PetscErrorCode ClothSetUp(CCloth)
    PetscErrorCode ClothStep(CCloth)
    PetscErrorCode ClothRun(CCloth)
    PetscErrorCode ClothView(CCloth, PetscViewer)
    PetscErrorCode ClothDestroy(CCloth *)
    PetscErrorCode ClothSetSteps(CCloth, PetscInt)
    PetscErrorCode ClothGetSteps(CCloth, PetscInt *)
    PetscErrorCode ClothGetType(CCloth, ClothType *)
    PetscErrorCode ClothGetTime(CCloth, PetscReal *, PetscInt *)
    PetscErrorCode ClothGetStats(CCloth, ClothStats *)
    PetscErrorCode ClothGetCounts(CCloth, PetscInt *, PetscInt *)
    PetscErrorCode ClothGetKSP(CCloth, PetscKSP *)
    PetscErrorCode ClothGetMatrix(CCloth, PetscMat *)
    PetscErrorCode ClothGetPositions(CCloth, PetscVec *)
    PetscErrorCode ClothRestorePositions(CCloth, PetscVec *)
    PetscErrorCode ClothGetVelocities(CCloth, PetscVec *)
    PetscErrorCode ClothRestoreVelocities(CCloth, PetscVec *)
    PetscErrorCode ClothGetNaturalPositions(CCloth, PetscVec *)
    PetscErrorCode ClothGetNaturalVelocities(CCloth, PetscVec *)
    PetscErrorCode ClothSetParticles(CCloth, PetscInt, const PetscReal *, const PetscReal *)
    PetscErrorCode ClothSetSprings(CCloth, PetscInt, const PetscInt *, const ClothSpringFamily *)
    PetscErrorCode ClothSetPinned(CCloth, PetscInt, const PetscInt *)
    PetscErrorCode ClothSetFaces(CCloth, PetscInt, const PetscReal *, PetscInt, const PetscInt *)
    PetscErrorCode ClothSetType(CCloth, ClothType)
    PetscErrorCode ClothSetTimeStep(CCloth, PetscReal)
    PetscErrorCode ClothGetTimeStep(CCloth, PetscReal *)
    PetscErrorCode ClothSetOptionsPrefix(CCloth, const char *)
    PetscErrorCode ClothGetOptionsPrefix(CCloth, const char **)
    PetscErrorCode ClothAddForce(CCloth, ClothForceFunction, void *, ClothContextDestroy)
    PetscErrorCode ClothGetMasses(CCloth, PetscVec *)


class Error(PETSc.Error):
    """A PETSc error raised in the hycloth library, carrying PETSc's message (the one that
    names the option or the step), not only the error code."""

    def __init__(self, ierr, message):
        PETSc.Error.__init__(self, ierr)
        self.message = message

    def __str__(self):
        return f"{self.message} (PETSc error {self.ierr})" if self.message else PETSc.Error.__str__(self)

    def __reduce__(self):
        return (type(self), (self.ierr, self.message))


# petsc4py 3.18 exports no CHKERR for cimport: this one raises, with PETSc's own message
cdef int CHKERR(PetscErrorCode ierr) except -1:
    cdef const char *text = NULL
    cdef char *specific = NULL
    if ierr == 0:
        return 0
    if ierr == PETSC_ERR_PYTHON and PyErr_Occurred():
        return -1  # a Python monitor or PC raised: let its own exception through
    PetscErrorMessage(ierr, &text, &specific)
    message = (specific or text or b"").decode(errors="replace").strip()
    raise Error(<int>ierr, message)


cdef Object hand_out(Object w, PetscObject o):
    """`w`, an empty petsc4py object, set on the library's object `o` with a reference of its own,
    which w's deallocation (or w.destroy()) gives back: the one way this module hands out an object
    the library keeps, so none can dangle when the library destroys or replaces its own."""
    if o == NULL:
        raise RuntimeError("the library handed out no object")  # a null petsc4py object would crash
    CHKERR(PetscObjectReference(o))
    w.obj[0] = o
    return w


cdef Vec owned_vec(PetscVec v):
    """A petsc4py Vec that takes over a Vec the library created for the caller"""
    cdef Vec w = Vec()
    w.vec = v
    return w


cdef PetscErrorCode force_callback(CCloth cloth, PetscReal t, PetscVec X, PetscVec V, PetscVec F, void *ctx) except PETSC_ERR_PYTHON with gil:
    """ClothAddForce's function for a Python callable: callable(t, X, V, F) with petsc4py Vecs that
    hold references of their own for the call, given back after it (a Vec kept is then empty)"""
    cdef Vec x = <Vec>hand_out(Vec(), <PetscObject>X)
    cdef Vec v = <Vec>hand_out(Vec(), <PetscObject>V)
    cdef Vec f = <Vec>hand_out(Vec(), <PetscObject>F)
    try:
        (<object>ctx)(t, x, v, f)
    finally:
        x.destroy()
        v.destroy()
        f.destroy()
    return 0


cdef PetscErrorCode force_context_destroy(void **ctx) with gil:
    """The callable's reference, given back when the cloth destroys its force"""
    if ctx[0] != NULL:
        Py_DECREF(<object>ctx[0])
        ctx[0] = NULL
    return 0


def check_scene_file(path, comm=None):
    """True on every rank if the YAML scene file opens and parses on rank 0; else False, after
    rank 0 has printed why (file, line, problem) on stderr. Collective."""
    cdef MPI_Comm ccomm = GetComm(comm if comm is not None else PETSc.COMM_WORLD, <MPI_Comm>NULL)
    args = [b"hycloth", b"-options_file_yaml", str(path).encode()]
    cdef char *argv[3]
    for i in range(3):
        argv[i] = args[i]
    return ClothCheckSceneFiles(ccomm, 3, argv) == 0


def read_yaml_options(path, comm=None):
    """The options of a YAML scene file as a list of (name without dash, value or None), read by
    PETSc's own YAML reader into a private database, so the global one is untouched."""
    cdef PetscOptions db = NULL
    cdef PetscInt n = 0
    cdef char **names = NULL
    cdef char **values = NULL
    cdef MPI_Comm ccomm = GetComm(comm if comm is not None else PETSc.COMM_WORLD, <MPI_Comm>NULL)
    cpath = str(path).encode()
    CHKERR(PetscOptionsCreate(&db))
    try:
        CHKERR(PetscOptionsInsertFileYAML(ccomm, db, cpath, PETSC_TRUE))
        # none of them has been queried, so "left" lists them all
        CHKERR(PetscOptionsLeftGet(db, &n, &names, &values))
        pairs = [(names[i].decode(), values[i].decode() if values[i] != NULL else None) for i in range(n)]
        CHKERR(PetscOptionsLeftRestore(db, &n, &names, &values))
    finally:
        PetscOptionsDestroy(&db)
    return pairs


cdef class ClothHandle:
    """One C Cloth object. Every method is one library call. Once destroyed, or once its set-up
    has failed (ClothSetUp leaves a half-built cloth: running it again would rebuild over it),
    every method but destroy() raises RuntimeError instead of calling the library."""
    cdef CCloth cloth
    cdef object _failed  # the set-up's error, or None

    def __cinit__(self):
        self.cloth = NULL
        self._failed = None

    def create(self, comm):
        cdef MPI_Comm ccomm = GetComm(comm, <MPI_Comm>NULL)
        if self.cloth != NULL:
            raise RuntimeError("this handle already holds a cloth")
        CHKERR(ClothCreate(ccomm, &self.cloth))

    cdef CCloth live(self) except NULL:
        if self.cloth == NULL:
            raise RuntimeError("the hycloth.Cloth has been destroyed: make a new one")
        if self._failed is not None:
            raise RuntimeError(f"the hycloth.Cloth's set-up failed ({self._failed}): destroy() it and make a new one")
        return self.cloth

    @property
    def alive(self):
        return self.cloth != NULL

    @property
    def failed(self):
        """The exception ClothSetUp raised, or None"""
        return self._failed

    def set_from_options(self):
        CHKERR(ClothSetFromOptions(self.live()))

    def set_up(self):
        cdef CCloth c = self.live()
        try:
            CHKERR(ClothSetUp(c))
        except BaseException as e:
            self._failed = e
            raise

    def step(self):
        CHKERR(ClothStep(self.live()))

    def run(self):
        CHKERR(ClothRun(self.live()))

    def set_steps(self, steps):
        CHKERR(ClothSetSteps(self.live(), steps))

    def get_steps(self):
        cdef PetscInt steps = 0
        CHKERR(ClothGetSteps(self.live(), &steps))
        return steps

    def view(self):
        CHKERR(ClothView(self.live(), NULL))

    def destroy(self):
        CHKERR(ClothDestroy(&self.cloth))

    def integrator(self):
        cdef ClothType integrator
        CHKERR(ClothGetType(self.live(), &integrator))
        return (<bytes>integrator).decode()

    def time(self):
        cdef PetscReal t = 0
        cdef PetscInt k = 0
        CHKERR(ClothGetTime(self.live(), &t, &k))
        return t, k

    def stats(self):
        cdef ClothStats s
        CHKERR(ClothGetStats(self.live(), &s))
        return s  # Cython makes the struct a dict, field names as in /stats

    def counts(self):
        cdef PetscInt n = 0
        cdef PetscInt c[3]
        CHKERR(ClothGetCounts(self.live(), &n, c))
        return n, (c[0], c[1], c[2])

    def ksp(self):
        cdef PetscKSP k = NULL
        CHKERR(ClothGetKSP(self.live(), &k))
        return hand_out(KSP(), <PetscObject>k) if k != NULL else None

    def matrix(self):
        cdef PetscMat a = NULL
        CHKERR(ClothGetMatrix(self.live(), &a))
        return hand_out(Mat(), <PetscObject>a) if a != NULL else None

    def positions(self):
        cdef PetscVec v = NULL
        CHKERR(ClothGetPositions(self.live(), &v))
        w = hand_out(Vec(), <PetscObject>v)
        CHKERR(ClothRestorePositions(self.cloth, &v))
        return w

    def velocities(self):
        cdef PetscVec v = NULL
        CHKERR(ClothGetVelocities(self.live(), &v))
        w = hand_out(Vec(), <PetscObject>v)
        CHKERR(ClothRestoreVelocities(self.cloth, &v))
        return w

    def set_options_prefix(self, prefix):
        cdef CCloth c = self.live()
        if prefix is None:
            CHKERR(ClothSetOptionsPrefix(c, NULL))
        else:
            text = str(prefix).encode()
            CHKERR(ClothSetOptionsPrefix(c, text))

    def options_prefix(self):
        cdef const char *prefix = NULL
        CHKERR(ClothGetOptionsPrefix(self.live(), &prefix))
        return (<bytes>prefix).decode() if prefix != NULL else None

    def option_used(self, name):
        """Whether PETSc's database holds `name` (no dash; with the prefix) and something read it"""
        cdef PetscBool used = PETSC_FALSE
        text = str(name).encode()
        CHKERR(PetscOptionsUsed(NULL, text, &used))
        return bool(used)

    def check_scene_keys(self, paths):
        args = [b"hycloth"]
        for path in paths:
            args += [b"-options_file_yaml", str(path).encode()]
        cdef char **argv = <char **>PyMem_Malloc(len(args) * sizeof(char *))
        if argv == NULL:
            raise MemoryError()
        try:
            for i in range(len(args)):
                argv[i] = args[i]
            CHKERR(ClothCheckSceneKeys(self.live(), len(args), argv))
        finally:
            PyMem_Free(argv)

    def set_particles(self, const PetscReal[::1] X, const PetscReal[::1] mass):
        cdef const PetscReal *x = NULL
        cdef const PetscReal *m = NULL
        if X.shape[0] != 3 * mass.shape[0]:
            raise ValueError(f"set_particles: {X.shape[0]} coordinates for {mass.shape[0]} masses: need 3 per particle")
        if mass.shape[0] > 0:
            x = &X[0]
            m = &mass[0]
        CHKERR(ClothSetParticles(self.live(), mass.shape[0], x, m))

    def set_springs(self, const PetscInt[::1] ends, const PetscInt[::1] families):
        cdef PetscInt ns = families.shape[0]
        cdef const PetscInt *e = NULL
        cdef ClothSpringFamily *fam = NULL
        cdef PetscInt s
        if ends.shape[0] != 2 * ns:
            raise ValueError(f"set_springs: {ends.shape[0]} ends for {ns} families: need 2 per spring")
        fam = <ClothSpringFamily *>PyMem_Malloc((ns if ns > 0 else 1) * sizeof(ClothSpringFamily))
        if fam == NULL:
            raise MemoryError()
        try:
            for s in range(ns):
                fam[s] = <ClothSpringFamily>families[s]
            if ns > 0:
                e = &ends[0]
            CHKERR(ClothSetSprings(self.live(), ns, e, fam))
        finally:
            PyMem_Free(fam)

    def set_faces(self, const PetscReal[::1] X, const PetscInt[::1] corners):
        cdef const PetscReal *x = NULL
        cdef const PetscInt *c = NULL
        if X.shape[0] % 3 or corners.shape[0] % 4:
            raise ValueError("set_faces: 3 coordinates per vertex and 4 corners per face")
        if X.shape[0] > 0:
            x = &X[0]
        if corners.shape[0] > 0:
            c = &corners[0]
        CHKERR(ClothSetFaces(self.live(), X.shape[0] // 3, x, corners.shape[0] // 4, c))

    def set_pinned(self, const PetscInt[::1] indices):
        cdef const PetscInt *idx = NULL
        if indices.shape[0] > 0:
            idx = &indices[0]
        CHKERR(ClothSetPinned(self.live(), indices.shape[0], idx))

    def set_type(self, name):
        text = str(name).encode()
        CHKERR(ClothSetType(self.live(), text))

    def set_time_step(self, dt):
        CHKERR(ClothSetTimeStep(self.live(), dt))

    def time_step(self):
        cdef PetscReal dt = 0
        CHKERR(ClothGetTimeStep(self.live(), &dt))
        return dt

    def add_force(self, callback):
        cdef CCloth c = self.live()
        Py_INCREF(callback)  # the cloth's reference, given back by force_context_destroy
        try:
            CHKERR(ClothAddForce(c, force_callback, <void *>callback, force_context_destroy))
        except BaseException:
            Py_DECREF(callback)
            raise

    def masses(self):
        cdef PetscVec m = NULL
        CHKERR(ClothGetMasses(self.live(), &m))
        return owned_vec(m)

    def natural_positions(self):
        cdef PetscVec v = NULL
        CHKERR(ClothGetNaturalPositions(self.live(), &v))
        return owned_vec(v)

    def natural_velocities(self):
        cdef PetscVec v = NULL
        CHKERR(ClothGetNaturalVelocities(self.live(), &v))
        return owned_vec(v)
