"""The scaling model (python/hycloth/scaling_model.py): calibrated from a 1-rank run it gives that
run's time back, divides the compute by the ranks for a balanced cloth, charges communication by
its counts, and scales the counts by the parts' geometry."""
import math

import pytest
from hycloth import scaling_model as model

NET = model.Network("test", alpha=2e-6, beta=1e9, alpha_reduce=3e-6)


def costs():
    # a 1-rank run: 1.0 s per step, of which assembly 0.2 s and solve 0.3 s, 1e6 particles, 3e5 rows, 5 iterations
    return model.calibrate(1.0, 0.2, 0.3, 1e6, 3e5, 5)


def test_the_calibration_run_is_reproduced():
    total, comm = model.predict(costs(), 1, 1e6, 3e5, 5, model.Traffic(0, 0, 0), NET)
    assert total == pytest.approx(1.0) and comm == 0


def test_balanced_compute_divides_by_the_ranks_and_time_shares_the_cores():
    none = model.Traffic(0, 0, 0)
    total, _ = model.predict(costs(), 4, 1e6 / 4, 3e5 / 4, 5, none, NET)
    assert total == pytest.approx(0.25)
    shared, _ = model.predict(costs(), 4, 1e6 / 4, 3e5 / 4, 5, none, NET, cores=2)
    assert shared == pytest.approx(0.5)
    # more iterations cost only the sweeps
    more, _ = model.predict(costs(), 4, 1e6 / 4, 3e5 / 4, 10, none, NET)
    assert more - total == pytest.approx(0.3 / 4)


def test_communication_is_charged_by_its_counts():
    traffic = model.Traffic(sends=100, bytes=1e6, reductions=10)
    total, comm = model.predict(costs(), 8, 1e6 / 8, 3e5 / 8, 5, traffic, NET)
    assert comm == pytest.approx(100 * 2e-6 + 1e6 / 1e9 + 10 * 3e-6 * 3)
    assert total == pytest.approx(1.0 / 8 + comm)


def test_the_part_grid_geometry():
    assert model.part_grid(2) == (2, 1) and model.part_grid(12) == (4, 3) and model.part_grid(1024) == (32, 32)
    n = 1e8
    assert model.boundary(n, 2) == pytest.approx(math.sqrt(n))  # one cut across the cloth
    assert model.boundary(n, 4) == pytest.approx(math.sqrt(n))  # two half cuts
    assert model.boundary(n, 1024) == pytest.approx(4 * math.sqrt(n / 1024))  # an inner part's four sides
    assert [model.neighbours(p) for p in (1, 2, 4, 9, 1024)] == [0, 1, 3, 8, 8]


def test_projected_traffic_scales_with_the_boundary_and_the_neighbours():
    measured = model.Traffic(sends=30, bytes=3e5, reductions=12)
    same = model.project_traffic(measured, 1e6, 4, 1e6, 4)
    assert (same.sends, same.bytes, same.reductions) == pytest.approx((30, 3e5, 12))
    far = model.project_traffic(measured, 1e6, 4, 1e8, 1024)
    assert far.sends == pytest.approx(30 * 8 / 3)
    assert far.bytes == pytest.approx(3e5 * 4 * math.sqrt(1e8 / 1024) / 1e3)
    assert far.reductions == 12
    assert model.project_traffic(measured, 1e6, 4, 1e6, 1).sends == 0
    with pytest.raises(ValueError, match="more than one rank"):
        model.project_traffic(measured, 1e6, 1, 1e6, 4)


def test_calibration_refuses_a_run_without_rows():
    with pytest.raises(ValueError, match="rows"):
        model.calibrate(1.0, 0.0, 0.0, 1e6, 0, 5)
