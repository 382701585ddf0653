"""Physics of the integrators, through the executable at 1 and 2 ranks, read back from HDF5."""
import h5py
import numpy as np
import pytest

from conftest import run_hycloth

SMALL = ["-hc_nx", "8", "-hc_ny", "8"]
TIGHT_CG = ["-ksp_type", "cg", "-pc_type", "jacobi", "-ksp_rtol", "1e-11"]


def energies(path):
    """Total energy per step, the initial state first."""
    with h5py.File(path, "r") as f:
        assert f.attrs["complete"] == 1
        s = f["stats"][:]
        e0 = f.attrs["initial_kinetic_energy"] + f.attrs["initial_potential_energy"]
    return np.concatenate([[e0], s["kinetic_energy"] + s["potential_energy"]])


def last_positions(path):
    with h5py.File(path, "r") as f:
        steps = sorted(f["steps"])
        return f["steps"][steps[-1]]["position"][:]


def run(tmp_path, name, args, ranks=1):
    return run_hycloth(args, ranks, tmp_path, output=tmp_path / f"{name}.h5").output


FREE_STRETCHED = SMALL + ["-hc_kd", "0", "-hc_effects", "none", "-hc_pins", "none", "-hc_initial_stretch", "1.1"]


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("integrator", ["explicit", "rk4"])
def test_explicit_methods_conserve_energy(tmp_path, integrator, ranks):
    # undamped, gravity-free, released stretched: the energy must stay within 1% of its start
    out = run(tmp_path, integrator, FREE_STRETCHED + ["-hc_integrator", integrator, "-hc_dt", "5e-5", "-hc_steps", "4000"], ranks)
    e = energies(out)
    drift = np.max(np.abs(e - e[0])) / abs(e[0])
    assert drift < 0.01, f"{integrator}: energy drifted by {drift:.3%}"


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("dt", ["1e-3", "5e-3", "3e-2"])
def test_implicit_never_increases_energy(tmp_path, dt, ranks):
    # With one spring law (kc = ks) the semi-implicit step only dissipates: no step gains energy
    # (beyond round-off), and at these steps it loses most of it.
    out = run(tmp_path, "implicit", FREE_STRETCHED + ["-hc_kc", "25", "-hc_integrator", "implicit", "-hc_dt", dt, "-hc_steps", "300"] + TIGHT_CG, ranks)
    e = energies(out)
    assert np.all(np.diff(e) <= 1e-12 * e[0]), f"largest gain {np.max(np.diff(e)):.3e} of {e[0]:.3e}"
    assert e[-1] < 0.5 * e[0]


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("dt", ["1e-3", "5e-3", "3e-2"])
def test_implicit_with_stiff_compression_stays_below_initial_energy(tmp_path, dt, ranks):
    # With kc = 10 ks the energy has a kink at the rest length, and one linearised step can gain a
    # little energy when springs cross it (seen: up to 7% of the current energy at h = 5e-3); the
    # total must still never exceed the initial energy.
    out = run(tmp_path, "implicit", FREE_STRETCHED + ["-hc_integrator", "implicit", "-hc_dt", dt, "-hc_steps", "300"] + TIGHT_CG, ranks)
    e = energies(out)
    assert e.max() <= e[0] * (1 + 1e-12), f"energy rose to {e.max():.6e} from {e[0]:.6e}"
    assert e[-1] < 0.5 * e[0]


@pytest.mark.parametrize("ranks", [1, 2])
def test_hybrid_with_every_particle_passing_is_explicit(tmp_path, ranks):
    common = SMALL + ["-hc_dt", "2e-4", "-hc_steps", "200"]
    explicit = last_positions(run(tmp_path, "explicit", common + ["-hc_integrator", "explicit"], ranks))
    hybrid_out = run(tmp_path, "hybrid", common + ["-hc_integrator", "hybrid", "-hc_hybrid_threshold", "1e300"], ranks)
    with h5py.File(hybrid_out, "r") as f:
        assert np.all(f["stats"]["implicit_particles"] == 0)
    assert np.max(np.abs(last_positions(hybrid_out) - explicit)) <= 1e-14


@pytest.mark.parametrize("ranks", [1, 2])
def test_hybrid_with_every_particle_failing_is_implicit(tmp_path, ranks):
    common = SMALL + ["-hc_dt", "5e-3", "-hc_steps", "100"] + TIGHT_CG
    implicit = last_positions(run(tmp_path, "implicit", common + ["-hc_integrator", "implicit"], ranks))
    hybrid_out = run(tmp_path, "hybrid", common + ["-hc_integrator", "hybrid", "-hc_hybrid_threshold", "0"], ranks)
    with h5py.File(hybrid_out, "r") as f:
        assert np.all(f["stats"]["implicit_particles"] == 64 - 2)  # every free particle
    assert np.max(np.abs(last_positions(hybrid_out) - implicit)) < 1e-8


@pytest.mark.parametrize("integrator", ["hybrid", "implicit", "explicit", "rk4"])
def test_results_do_not_depend_on_rank_count(tmp_path, integrator):
    args = ["-hc_nx", "12", "-hc_ny", "10", "-hc_steps", "50", "-hc_integrator", integrator, "-ksp_rtol", "1e-12"]
    if integrator in ("explicit", "rk4"):
        args += ["-hc_dt", "2e-4"]
    runs = {n: run(tmp_path, f"np{n}", args, ranks=n) for n in (1, 2, 3)}
    ref = last_positions(runs[1])
    with h5py.File(runs[1], "r") as f:
        ref_stats = f["stats"][:]
    for n in (2, 3):
        assert np.max(np.abs(last_positions(runs[n]) - ref)) < 1e-9, f"{n} ranks"
        with h5py.File(runs[n], "r") as f:
            s = f["stats"][:]
        np.testing.assert_array_equal(s["implicit_particles"], ref_stats["implicit_particles"])
        np.testing.assert_array_equal(s["subregions"], ref_stats["subregions"])


@pytest.mark.parametrize("ranks", [1, 2])
@pytest.mark.parametrize("integrator", ["implicit", "hybrid"])
def test_damped_hanging_cloth_comes_to_rest(tmp_path, integrator, ranks):
    # 10x10 cloth hanging from its top corners with strong spring damping, 4 s at h = 1/100
    args = ["-hc_nx", "10", "-hc_ny", "10", "-hc_kd", "0.05", "-hc_ks", "200", "-hc_kc", "2000", "-hc_dt", "0.01",
            "-hc_steps", "400", "-hc_integrator", integrator, "-hc_output_every", "400"]
    out = run(tmp_path, integrator, args, ranks)
    with h5py.File(out, "r") as f:
        s = f["stats"][:]
        x = f["steps/000400/position"][:]
        rest = f["mesh/rest_position"][:]
        springs = f["mesh/springs"][:]
        family = f["mesh/spring_family"][:]
        pinned = f["mesh/pinned"][:]
    assert s["kinetic_energy"][-1] < 1e-6, "still moving"
    np.testing.assert_array_equal(x[pinned], rest[pinned])  # pins do not move
    structural = springs[family == 0]
    length = np.linalg.norm(x[structural[:, 0]] - x[structural[:, 1]], axis=1)
    rest_length = np.linalg.norm(rest[structural[:, 0]] - rest[structural[:, 1]], axis=1)
    strain = length / rest_length - 1
    assert strain.max() < 0.5, f"max strain {strain.max():.2f}"
    # it hangs below its pins, within reach of them
    assert np.all(x[:, 2] <= rest[pinned, 2].max() + 1e-9)
    assert np.linalg.norm(x - x[pinned[0]], axis=1).max() < 1.5 * 1.5
