"""hycloth.Cloth's C-API counterparts driven under mpiexec, for tests/test_python_api.py.

    mpiexec -n R build/venv/bin/python tests/api_driver.py SPEC.json OUT.pickle [PETSc options]

As tests/python_driver.py: SPEC.json holds [[scenario, {arguments}], ...], each runs on every rank
in order and rank 0 pickles {key: result}. Positions are gathered in input order, so results do
not depend on the partition."""
import sys

import petsc4py

petsc4py.init([sys.argv[0]] + sys.argv[3:])

import numpy as np  # noqa: E402
from mpi4py import MPI  # noqa: E402
from petsc4py import PETSc  # noqa: E402

import hycloth  # noqa: E402
from driver_main import drive  # noqa: E402

COMM = MPI.COMM_WORLD


def trajectory(cloth, steps):
    """The positions in input order (rank 0) after each of `steps` steps, and the last stats"""
    frames = []
    for _ in range(steps):
        cloth.step()
        frames.append(cloth.get_positions(gather=True))
    return {"frames": frames, "stats": cloth.stats()}


def alone(options, prefix, steps):
    """One Cloth, alone in the process"""
    with hycloth.Cloth(options=options, prefix=prefix) as cloth:
        out = trajectory(cloth, steps)
        out["ksp_type"] = cloth.ksp.getType() if cloth.ksp is not None else None
        out["ksp_prefix"] = cloth.ksp.getOptionsPrefix() if cloth.ksp is not None else None
        out["integrator"], out["particles"] = cloth.integrator, cloth.particles
        out["options_prefix"] = cloth.options_prefix
    return out


def together(first, second, steps, outputs):
    """Two Cloths alive at once, made one after the other and stepped in turn, then each run()
    writing its output file (outputs: the two paths)"""
    (opt_a, prefix_a), (opt_b, prefix_b) = first, second
    a = hycloth.Cloth(options={**opt_a, "hc_output": outputs[0]}, prefix=prefix_a)
    b = hycloth.Cloth(options={**opt_b, "hc_output": outputs[1]}, prefix=prefix_b)
    try:
        frames = {"a": [], "b": []}
        for _ in range(steps):
            for key, cloth in (("a", a), ("b", b)):
                cloth.step()
                frames[key].append(cloth.get_positions(gather=True))
        out = {"frames": frames}
        for key, cloth in (("a", a), ("b", b)):
            out[f"{key}_ksp_type"] = cloth.ksp.getType() if cloth.ksp is not None else None
            out[f"{key}_integrator"], out[f"{key}_particles"] = cloth.integrator, cloth.particles
        a.run(2)  # the output files, with their recorded options
        b.run(2)
        out["database_during"] = PETSc.Options().getAll()
    finally:
        a.destroy()
        b.destroy()
    out["database_after"] = PETSc.Options().getAll()
    return out


def prefix_isolation(prefix):
    """Options under no prefix are not a prefixed cloth's; its KSP, stiff KSP and errors carry the prefix"""
    db = PETSc.Options()
    db.setValue("hc_nx", "5")  # unprefixed: for the executable's name, not this cloth's
    out = {}
    with hycloth.Cloth(options={"hc_ny": 4, "hc_output": "none"}, prefix=prefix) as cloth:
        out["particles"] = cloth.particles  # 32 x 4: -hc_nx 5 unseen
        out["ksp_prefix"] = cloth.ksp.getOptionsPrefix()
        out["integrator"] = cloth.integrator
    db.delValue("hc_nx")
    # after its first step a cloth warns of its own unused options, not another live cloth's
    other = hycloth.Cloth(options={"hc_nx": 4, "hc_ny": 4, "hc_output": "none", "hc_unused_other": 1}, prefix="other_")
    with hycloth.Cloth(options={"hc_nx": 4, "hc_ny": 4, "hc_output": "none", "hc_steps": 1, "hc_fallback_ksp_max_it": 5}, prefix=prefix) as cloth:
        cloth.run()
    other.destroy()
    try:
        hycloth.Cloth(options={"hc_nx": 1, "hc_output": "none"}, prefix=prefix)
        out["error"] = None
    except hycloth.Error as e:
        out["error"] = str(e)
    out["database_after"] = PETSc.Options().getAll()
    return out


def user_mesh(options, steps, output):
    """A grid run's /mesh given back through set_particles, set_springs and set_pinned: the same
    cloth, stepped the same"""
    with hycloth.Cloth(options={**options, "hc_output": output}) as grid:
        grid.run(steps)
        grid_end = grid.get_positions(gather=True)
        grid_counts = (grid.particles, grid.spring_counts)
    mesh = None
    if COMM.rank == 0:
        with hycloth.open(output) as run:
            mesh = (run.mesh.rest_position, run.mesh.mass, run.mesh.springs, run.mesh.spring_family, run.mesh.pinned)
    x, m, ends, families, pinned = COMM.bcast(mesh, root=0)
    given = {k: v for k, v in options.items() if k not in ("hc_nx", "hc_ny", "hc_width", "hc_height", "hc_pins")}
    with hycloth.Cloth(options={**given, "hc_output": "none"}) as cloth:
        cloth.set_particles(x, m)
        cloth.set_springs(ends, [hycloth.cloth.SPRING_FAMILIES[f] for f in families])
        cloth.set_pinned(pinned)  # /mesh/pinned: the input indices
        for _ in range(steps):
            cloth.step()
        return {"rest": x, "grid": grid_end, "given": cloth.get_positions(gather=True), "grid_counts": grid_counts,
                "given_counts": (cloth.particles, cloth.spring_counts)}


def faces_mesh(options, mesh, steps, output):
    """A mesh file's vertices and faces (from its run's /mesh) given back through set_faces: the
    same cloth, stepped the same"""
    with hycloth.Cloth(options={**options, "hc_mesh": mesh, "hc_output": output}) as filed:
        filed.run(steps)
        filed_end = filed.get_positions(gather=True)
        filed_counts = (filed.particles, filed.spring_counts)
    arrays = None
    if COMM.rank == 0:
        with hycloth.open(output) as run:
            arrays = (run.mesh.rest_position, run.mesh.faces, run.mesh.pinned)
    x, faces, pinned = COMM.bcast(arrays, root=0)
    given = {k: v for k, v in options.items() if k != "hc_pin_indices"}
    with hycloth.Cloth(options={**given, "hc_output": "none"}) as cloth:
        cloth.set_faces(x, faces)
        cloth.set_pinned(pinned)
        for _ in range(steps):
            cloth.step()
        return {"rest": x, "filed": filed_end, "given": cloth.get_positions(gather=True), "filed_counts": filed_counts,
                "given_counts": (cloth.particles, cloth.spring_counts), "face_size": faces.shape[1]}


def meshio_mesh(options, path, steps, read=None):
    """A mesh file run as -hc_mesh, and the same file (or `read`, the same mesh in another format)
    read by meshio and given by Cloth.from_mesh: the same cloth, stepped the same"""
    import meshio

    with hycloth.Cloth(options={**options, "hc_mesh": path}) as filed:
        for _ in range(steps):
            filed.step()
        filed_end, filed_counts = filed.get_positions(gather=True), (filed.particles, filed.spring_counts)
    with hycloth.Cloth.from_mesh(meshio.read(read or path), options=options) as given:
        for _ in range(steps):
            given.step()
        return {"filed": filed_end, "given": given.get_positions(gather=True), "filed_counts": filed_counts,
                "given_counts": (given.particles, given.spring_counts)}


def meshio_refused(points, cells):
    """What from_mesh, or the set-up that checks the mesh, says of a meshio.Mesh(points, cells):
    the exception's type and message"""
    import meshio

    try:
        with hycloth.Cloth.from_mesh(meshio.Mesh(np.array(points, dtype=float), [(kind, np.array(c)) for kind, c in cells]),
                                     options={"hc_output": "none"}) as cloth:
            cloth.set_up()
    except Exception as e:  # the test reads which one, and its words
        return {"type": type(e).__name__, "message": str(e)}
    return {"type": None, "message": ""}


def setters(options):
    """set_type, set_time_step, set_steps and their getters"""
    with hycloth.Cloth(options=options) as cloth:
        cloth.set_type("implicit")
        cloth.set_time_step(2e-3)
        cloth.set_steps(7)
        cloth.integrator = "rk4"
        out = {"integrator": cloth.integrator, "time_step": cloth.time_step, "requested_steps": cloth.requested_steps}
        cloth.step()
        out["time"] = cloth.time
        masses = cloth.masses
        out["mass_total"] = COMM.allreduce(float(masses.sum()))
        out["mass_rows"] = COMM.allreduce(masses.size)
    return out


class ExtraGravity:
    """F += m g': the cloth's masses in the partition's order, asked at the first call"""

    def __init__(self, cloth, g):
        self.cloth, self.g, self.calls, self.m = cloth, np.asarray(g, dtype=float), 0, None

    def __call__(self, t, X, V, F):
        if self.m is None:
            self.m = self.cloth.masses
        assert X.getBlockSize() == 3 and F.getLocalSize() == 3 * self.m.size
        f = F.getArray().reshape(-1, 3)
        f += self.m[:, None] * self.g
        self.calls += 1


def added_force(options, gravity, extra, steps):
    """-hc_gravity g + g' against -hc_gravity g with add_force adding m g'"""
    g_total = [a + b for a, b in zip(gravity, extra)]
    with hycloth.Cloth(options={**options, "hc_gravity": g_total}) as cloth:
        x0 = cloth.get_positions(gather=True)
        reference = trajectory(cloth, steps)
    with hycloth.Cloth(options={**options, "hc_gravity": list(gravity)}) as cloth:
        force = ExtraGravity(cloth, extra)
        cloth.add_force(force)
        forced = trajectory(cloth, steps)
        calls = COMM.allreduce(force.calls, MPI.MIN), COMM.allreduce(force.calls, MPI.MAX)
    return {"reference": reference, "forced": forced, "calls": calls, "x0": x0}


def force_error(options, ranks_raising):
    """An exception in the force callback: step() raises it where it was raised (hycloth.Error
    elsewhere), and the cloth can still be destroyed"""
    def fail(t, X, V, F):
        if COMM.rank in ranks_raising:
            raise ZeroDivisionError(f"raised in the force at t = {t}")

    out = {}
    with hycloth.Cloth(options=options) as cloth:
        cloth.set_up()  # (a force added before is called during the set-up too)
        cloth.add_force(fail)
        try:
            cloth.step()
            out["raised"] = None
        except ZeroDivisionError as e:
            out["raised"], out["message"] = type(e).__name__, str(e)
        except hycloth.Error as e:
            out["raised"], out["message"] = type(e).__name__, str(e)
    out["all"] = COMM.gather((out["raised"], out.get("message")), root=0)
    return out


def scene_keys(good, unused, prefix):
    """check_scene_keys() after set_up: a scene whose keys the cloth all used passes; one with an
    option of an effect the scene lacks raises hycloth.Error naming it"""
    out = {}
    for key, path in (("good", good), ("unused", unused)):
        with hycloth.Cloth(options={"options_file_yaml": path, "hc_output": "none"}, prefix=prefix) as cloth:
            try:
                cloth.check_scene_keys()
                out[key] = None
            except hycloth.Error as e:
                out[key] = str(e)
            out[f"{key}_particles"] = cloth.particles
    return out


SCENARIOS = {f.__name__: f for f in (alone, together, prefix_isolation, user_mesh, faces_mesh, meshio_mesh, meshio_refused, setters,
                                      added_force, force_error, scene_keys)}


if __name__ == "__main__":
    drive(SCENARIOS, COMM)
