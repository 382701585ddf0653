"""The trajectories a refactor must keep: every scene of meshes/ under every integrator, 100 steps,
and variants through each path of the step (Newton, contact in the solve, the CG fallback, local
subregion solves, 2 ranks, ghost forces, AIJ refill, mesh input, moving pins, regions).

`make_reference.py` ran these once on the code before the architecture change (issue 12) and
stored the positions and velocities after the last step in `trajectories.npz`;
`tests/test_reference_trajectories.py` runs them again and compares."""
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
MESHES = REPO / "meshes"
# the scenes of meshes/ when the references were made (a scene added later has no reference: its
# own tests cover it, and a reference made for it would record the code as it is now)
SCENES = ["drape_25x9", "drape_32x32", "flag", "flag_hem", "hanging", "pendulum", "sphere_drape", "tablecloth"]
INTEGRATORS = ["explicit", "rk4", "implicit", "hybrid"]
STEPS = 100
# what was the default when the references were made and is a choice now: the step's own KSP every
# step (the solver policy, issue 14), and the partition by particles only (the partition weighed by
# the implicit rows, issue 15, moves flag_hem's hem between the ranks: SOR is block Jacobi across
# them, so its trajectory at 2 ranks moves by the solver's tolerance, 4e-9)
SOLVER = ["-hc_solver", "ksp", "-hc_partition_weights", "none"]
# and the step before issue 16: the paper's single linearisation (or -hc_newton_its N iterating by the
# residual alone), and the kinetic-energy check alone (the total-energy check stops the unstable
# explicit runs here, drape_32x32 and hanging, at step 16)
STEP = ["-hc_newton_energy", "false", "-hc_blowup_energy_factor", "1e6"]


def scene(name):
    return ["-options_file_yaml", str(MESHES / f"{name}.yaml")]


def cases():
    """name -> (ranks, arguments without output options)"""
    out = {}
    for s in SCENES:
        for integ in INTEGRATORS:
            out[f"{s}-{integ}"] = (1, scene(s) + ["-hc_integrator", integ])
    stiff = ["-hc_ks", "2500", "-hc_kc", "2500", "-hc_dt", str(1 / 30)]
    variants = {
        "pendulum-hybrid-newton": (1, scene("pendulum") + ["-hc_dt", "0.01", "-hc_newton_its", "8"]),
        "pendulum-implicit-newton-2": (2, scene("pendulum") + ["-hc_integrator", "implicit", "-hc_dt", "0.01", "-hc_newton_its", "8"]),
        "pendulum-hybrid-fallback": (1, scene("pendulum") + stiff),
        "pendulum-hybrid-nocompression-stiff-cg": (1, scene("pendulum") + stiff + ["-ksp_type", "cg"]),
        "sphere_drape-implicit-contact": (1, scene("sphere_drape") + ["-hc_integrator", "implicit", "-hc_dt", "0.01"]),
        "sphere_drape-hybrid-contact-2": (2, scene("sphere_drape") + ["-hc_dt", "0.01", "-ksp_type", "cg"]),
        "tablecloth-hybrid-project": (1, scene("tablecloth") + ["-hc_dt", "0.005", "-hc_contact", "project"]),
        "tablecloth-implicit-contact-newton": (1, scene("tablecloth") + ["-hc_integrator", "implicit", "-hc_dt", str(1 / 30), "-hc_newton_its", "5"]),
        "flag_hem-hybrid-2": (2, scene("flag_hem")),
        "flag_hem-hybrid-local-2": (2, scene("flag_hem") + ["-hc_subregion_solve", "local"]),
        "flag_hem-hybrid-local-1": (1, scene("flag_hem") + ["-hc_subregion_solve", "local"]),
        "flag_hem-hybrid-allrows": (1, scene("flag_hem") + ["-hc_system_all_rows"]),
        "flag_hem-hybrid-nofill": (1, scene("flag_hem") + ["-hc_aij_fill", "false"]),
        "flag_hem-hybrid-baij": (1, scene("flag_hem") + ["-mat_type", "baij"]),
        "flag-implicit-redundant-2": (2, scene("flag") + ["-hc_integrator", "implicit", "-hc_ghost_forces", "redundant"]),
        "flag-rk4-2": (2, scene("flag") + ["-hc_integrator", "rk4"]),
        "flag-explicit-2": (2, scene("flag") + ["-hc_integrator", "explicit"]),
        "drape_32x32-implicit-2": (2, scene("drape_32x32") + ["-hc_integrator", "implicit"]),
        "drape_32x32-hybrid-zero-guess": (1, scene("drape_32x32") + ["-hc_initial_guess", "zero", "-hc_dt", "0.004"]),
        "hanging-hybrid-pins-moving": (1, scene("hanging") + ["-hc_pin_velocity", "0.5,0,0.2", "-hc_dt", "0.004"]),
        "hanging-hybrid-stretched": (1, scene("hanging") + ["-hc_initial_stretch", "1.3", "-hc_dt", "0.003"]),
        "disk-hybrid-mesh": (1, ["-hc_mesh", str(MESHES / "disk.obj"), "-hc_pin_indices", "0,1", "-hc_dt", "0.002"]),
        "disk-implicit-mesh-2": (2, ["-hc_mesh", str(MESHES / "disk.obj"), "-hc_pin_indices", "0,1", "-hc_integrator", "implicit", "-hc_dt", "0.01"]),
        "square_tri-hybrid": (1, ["-hc_mesh", str(MESHES / "square_tri.obj"), "-hc_pin_indices", "0", "-hc_dt", "0.002"]),
        "default-hybrid-3": (3, ["-hc_nx", "20", "-hc_ny", "20", "-hc_dt", "0.003"]),
        "default-hybrid-metis-recursive-2": (2, ["-hc_nx", "20", "-hc_ny", "20", "-hc_partition", "metis_recursive", "-hc_dt", "0.003"]),
    }
    out.update(variants)
    # the references were made before the solver policy (issue 14): they run with the solve they were
    # made with, each integrator's own KSP every step; the policy's trajectories are checked against
    # the exactly solved step in tests/test_solver_policy.py
    return {name: (ranks, args + SOLVER + STEP + ([] if "-hc_newton_its" in args else ["-hc_newton_its", "1"])) for name, (ranks, args) in out.items()}
