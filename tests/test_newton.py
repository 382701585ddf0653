"""-hc_newton_its: Newton iterations on the backward Euler step (src/integrators/newton.c).

The check is independent of the C code: from two consecutive output frames, this file computes the
backward Euler residual M (v1 - v0) - h f(x1, v1) itself (spring forces as src/model/springs.c defines
them, gravity) and asserts that the iterations drive it to the tolerance asked for, where the
paper's single linearisation leaves it large. The scene: a 6x6 drape pulled by its pins at
(10, 0, 5) m/s with h = 1e-2 s, so that a step moves the pins about the spacing across their
springs (docs/stability.md, finding 5). The hybrid's criterion sends the structural springs implicit there
(kappa 0.33 at an interior particle) and most shear and bending springs explicit."""
import h5py
import numpy as np
import pytest
from hycloth import runs, stability

from conftest import REPO

H, STEPS = 1e-2, 3
SCENE = ["-hc_nx", 6, "-hc_ny", 6, "-hc_dt", H, "-hc_steps", STEPS, "-hc_output_every", 1, "-hc_pin_velocity", "10,0,5",
         "-ksp_type", "cg", "-ksp_rtol", 1e-13]


def spring_forces(x, v, springs, family, rest, material, kd):
    """Each particle's spring force: f_a = -k (l - L) u - kd ((v_a - v_b).u) u, k_c for a
    compressed structural spring (src/model/springs.c)."""
    d = x[springs[:, 0]] - x[springs[:, 1]]
    length = np.linalg.norm(d, axis=1)
    u = d / length[:, None]
    k = np.array([material[f][0] for f in family])
    kc = np.array([material[f][1] for f in family])
    stiffness = np.where((length < rest) & (family == 0), kc, k)
    vrel = np.sum((v[springs[:, 0]] - v[springs[:, 1]]) * u, axis=1)
    fa = (-stiffness * (length - rest) - kd * vrel)[:, None] * u
    f = np.zeros_like(x)
    np.add.at(f, springs[:, 0], fa)
    np.add.at(f, springs[:, 1], -fa)
    return f


def implicit_springs(x, springs, family, rest, material, kd, mass, pinned, threshold=0.2):
    """The hybrid's split at positions x (src/integrators/hybrid.c): kappa_F(i) = (h/m_i)(k_F(i) h + 2 kd)
    with k_F(i) the largest tangent stiffness of i's family-F springs; a spring is implicit unless
    both its ends pass its family (a pinned particle passes)."""
    length = np.linalg.norm(x[springs[:, 0]] - x[springs[:, 1]], axis=1)
    k = np.array([material[f][0] for f in family])
    kc = np.array([material[f][1] for f in family])
    stiffness = np.where((length < rest) & (family == 0), kc, k)
    kmax = np.zeros((len(mass), 3))
    for end in (0, 1):
        np.maximum.at(kmax, (springs[:, end], family), stiffness)
    passes = H / mass[:, None] * (kmax * H + 2 * kd) <= threshold
    passes[pinned] = True
    both = passes[springs[:, 0], family] & passes[springs[:, 1], family]
    return ~both & ~(np.isin(springs[:, 0], pinned) & np.isin(springs[:, 1], pinned))


def backward_euler_residuals(path, hybrid=False):
    """Per step, over the system's rows (free particles with an implicit spring): the residual of
    backward Euler for the implicit springs, M (v1 - v0) - h (f(x0, v0) - f_I(x0, v0) + f_I(x1, v1))
    with f_I the implicit springs' forces (all springs but for the hybrid's split), over
    |h f(x0, v0)| + |M v0| there: the stats' newton_residual. Also the largest |x1 - x0 - h v1|,
    the largest explicit residual |M (v1 - v0) - h f(x0, v0)| of the other free particles, and the
    fewest explicit springs in a step."""
    with h5py.File(path, "r") as f:
        options = f.attrs["options"]
        options = options.decode() if isinstance(options, bytes) else str(options)
        mesh = {k: f["mesh"][k][()] for k in ("rest_position", "mass", "springs", "spring_family", "pinned")}
        frames = [(f["steps"][k]["position"][()], f["steps"][k]["velocity"][()]) for k in sorted(f["steps"], key=int)]
        stats = f["stats"][()]
    springs = mesh["springs"].reshape(-1, 2)
    family = mesh["spring_family"]
    rest = np.linalg.norm(mesh["rest_position"][springs[:, 0]] - mesh["rest_position"][springs[:, 1]], axis=1)
    material, g = stability.materials(options), stability.gravity(options)
    kd = float(stability.option_value(options, "hc_kd"))
    mass = mesh["mass"]
    m = mass[:, None]
    free = np.ones(len(m), bool)
    free[mesh["pinned"]] = False
    residuals, drift, explicit, explicit_springs = [], 0.0, 0.0, len(springs)
    for (x0, v0), (x1, v1) in zip(frames, frames[1:]):
        split = implicit_springs(x0, springs, family, rest, material, kd, mass, mesh["pinned"]) if hybrid else np.ones(len(springs), bool)
        explicit_springs = min(explicit_springs, int(np.sum(~split)))
        rows = np.zeros(len(m), bool)
        rows[springs[split].ravel()] = True
        rows &= free
        f0 = spring_forces(x0, v0, springs, family, rest, material, kd) + m * g
        fi0 = spring_forces(x0, v0, springs[split], family[split], rest[split], material, kd)
        fi1 = spring_forces(x1, v1, springs[split], family[split], rest[split], material, kd)
        r = (m * (v1 - v0) - H * (f0 - fi0 + fi1))[rows]
        ref = np.linalg.norm(H * f0[rows]) + np.linalg.norm((m * v0)[rows])
        residuals.append(np.linalg.norm(r) / ref)
        drift = max(drift, float(np.max(np.abs(x1 - x0 - H * v1))))
        others = free & ~rows
        if others.any():
            explicit = max(explicit, float(np.max(np.abs(m * (v1 - v0) - H * f0)[others])))
    return np.array(residuals), drift, stats, explicit, explicit_springs


def run(tmp_path, args, ranks=1):
    result = runs.run(SCENE + list(args), ranks, cwd=tmp_path, output=tmp_path / "run.h5")
    assert result.returncode == 0, " ".join(result.error_message) or result.stderr[-2000:]
    return result.output


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("integrator", ["implicit", "hybrid"])
def test_newton_iterations_solve_backward_euler(tmp_path, integrator, ranks):
    """With -hc_newton_its 60 -hc_newton_rtol 1e-9 every step satisfies backward Euler to 1e-8 as
    measured here, the stats report the same residual and more than one linearisation, fewer than
    allowed (the first step takes about 31: the Jacobian is the modified one, so the convergence is
    linear); the paper's single linearisation misses it by more than 1e-3 at these steps. In the hybrid only the
    implicit springs move to the end state; its split is recomputed here from each step's start."""
    newton = run(tmp_path, ["-hc_integrator", integrator, "-hc_newton_its", 60, "-hc_newton_rtol", 1e-9, "-hc_newton_energy", "false"], ranks)
    residuals, drift, stats, explicit, explicit_springs = backward_euler_residuals(newton, hybrid=integrator == "hybrid")
    if integrator == "hybrid":
        assert explicit_springs > 50, "the hybrid's split must leave springs explicit, or it tests nothing of its own"
    assert drift < 1e-12, "x1 = x0 + h v1 must hold"
    assert explicit < 1e-15, "the explicit particles keep the explicit update"
    assert np.all(residuals < 1e-8), residuals
    assert np.all(stats["newton_iterations"] > 1) and np.all(stats["newton_iterations"] < 60), stats["newton_iterations"]
    assert np.all(stats["newton_residual"] < 1e-9), stats["newton_residual"]
    np.testing.assert_allclose(stats["newton_residual"], residuals, rtol=0.5, atol=1e-11)

    single = run(tmp_path, ["-hc_integrator", integrator, "-hc_newton_its", 1], ranks)
    residuals, _, stats, _, _ = backward_euler_residuals(single, hybrid=integrator == "hybrid")
    assert np.all(residuals > 1e-3), residuals
    assert np.all(stats["newton_iterations"] == 1) and np.all(stats["newton_residual"] == 0)


def test_newton_with_local_subregion_solves(tmp_path):
    """-hc_subregion_solve local at 2 ranks: the Newton iterations go through the subregions'
    own KSPs and meet backward Euler all the same."""
    residuals, _, stats, _, _ = backward_euler_residuals(run(tmp_path, ["-hc_integrator", "implicit", "-hc_subregion_solve", "local",
                                                                          "-hc_newton_its", 60, "-hc_newton_rtol", 1e-9, "-hc_newton_energy", "false"], 2))
    assert np.all(residuals < 1e-8), residuals
    assert np.all(stats["newton_iterations"] > 1)


def test_newton_stops_at_its_tolerance(tmp_path):
    """The default -hc_newton_rtol 1e-4 stops after fewer iterations than 1e-9, each step within it."""
    loose = backward_euler_residuals(run(tmp_path, ["-hc_integrator", "implicit", "-hc_newton_its", 60, "-hc_newton_energy", "false"]))
    tight = backward_euler_residuals(run(tmp_path, ["-hc_integrator", "implicit", "-hc_newton_its", 60, "-hc_newton_rtol", 1e-9, "-hc_newton_energy", "false"]))
    assert np.all(loose[0] < 1e-4), loose[0]
    assert np.all(tight[0] < 1e-8), tight[0]
    assert loose[2]["newton_iterations"].sum() < tight[2]["newton_iterations"].sum()


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("integrator", ["implicit", "hybrid"])
def test_default_iterates_where_the_paper_step_gains_energy(tmp_path, integrator, ranks):
    """On the defaults the paper's step is kept where it gains no energy and iterated elsewhere: on
    the stiff drape at 1/30 s (10x10, issue 14's scene) the paper's step alone gains up to 0.04 J
    in a step as the cloth swings; the default keeps it in the first steps, iterates the later
    ones, and no step's total energy rises"""
    scene = ["-options_file_yaml", REPO / "meshes" / "stiff_drape.yaml", "-hc_nx", 10, "-hc_ny", 10, "-hc_steps", 15, "-hc_output_every", 1000,
             "-hc_integrator", integrator]

    def rises(args):
        result = runs.run(scene + args, ranks, cwd=tmp_path, output=tmp_path / "drape.h5", check=True)
        with h5py.File(result.output) as f:
            stats, e0 = f["stats"][:], f.attrs["initial_kinetic_energy"] + f.attrs["initial_potential_energy"]
        return np.diff(np.concatenate([[e0], stats["kinetic_energy"] + stats["potential_energy"]])), stats, abs(e0)

    paper, _, _ = rises(["-hc_newton_its", 1])
    assert paper.max() > 1e-2
    default, stats, scale = rises([])
    assert (default <= 1e-10 * scale).all(), default
    assert (stats["newton_iterations"] == 1).any() and (stats["newton_iterations"] > 1).any()
    assert (stats["newton_residual"][stats["newton_iterations"] == 1] == 0).all()  # kept unmeasured


@pytest.mark.parametrize("option, value, message", [
    ("-hc_newton_its", "0", "-hc_newton_its must be at least 1, not 0"),
    ("-hc_newton_rtol", "-1", "-hc_newton_rtol must be a finite non-negative number, not -1"),
    ("-hc_newton_rtol", "nan", "-hc_newton_rtol must be a finite non-negative number, not nan"),
])
def test_bad_newton_options_are_rejected(tmp_path, option, value, message):
    result = runs.run(SCENE + [option, value], cwd=tmp_path, output=tmp_path / "run.h5", timeout=120)
    assert result.returncode != 0
    assert message in " ".join(result.error_message)
    assert not result.output.exists()
