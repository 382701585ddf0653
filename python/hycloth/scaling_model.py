"""A performance model of the step, calibrated from measured runs (scripts/scaling, docs/scaling.md).

The step's time on the slowest rank is modelled as

    T(P) = c_particle * n_max + (c_assembly + c_sweep * its) * r_max
           + sends * alpha + bytes / beta + reductions * alpha_reduce * ceil(log2 P)

- n_max, r_max: the largest rank's particles and implicit rows (the partition's, not a timing);
- c_particle: seconds per particle per step of everything but the matrix (forces, criterion,
  subregions, output, the update), c_assembly seconds per implicit row, c_sweep seconds per
  implicit row and KSP iteration: all from 1-rank runs, where nothing is communicated;
- sends and bytes: the messages and bytes one rank sends per step (ghost exchanges and the
  MatMult's scatters), reductions the all-reduces per step: counts the log records, not times;
- alpha, beta: point-to-point latency and bandwidth; alpha_reduce: the latency of one stage of a
  reduction tree (an all-reduce of P ranks takes ceil(log2 P) stages).

On a machine with fewer cores than ranks the ranks share the cores, so the compute terms are
multiplied by P / cores there. Projections to other sizes scale the counts by the geometry of a
square cloth cut into a near-square grid of P parts (what `-hc_partition grid` makes, and METIS
nearly): the bytes a rank sends grow with its part's cut boundary, about 4 sqrt(n / P) for an
inner part, and its messages with its neighbours, up to eight."""
from dataclasses import dataclass
import math


@dataclass(frozen=True)
class Network:
    """Point-to-point latency alpha (s), bandwidth beta (bytes/s), and one reduction stage's
    latency alpha_reduce (s)."""
    name: str
    alpha: float
    beta: float
    alpha_reduce: float


# A typical cluster interconnect (100-200 Gb/s InfiniBand class): the model's assumption beyond
# this machine, stated in docs/scaling.md
CLUSTER = Network("cluster (assumed: 1.5 us latency, 10 GB/s, 2 us per reduction stage)", 1.5e-6, 10e9, 2e-6)


@dataclass(frozen=True)
class Costs:
    """Per-unit compute costs from a 1-rank run (seconds per step)."""
    particle: float  # per particle: everything but assembly and solve
    assembly: float  # per implicit row
    sweep: float     # per implicit row and KSP iteration


def calibrate(step, assembly, solve, particles, rows, iterations):
    """Costs from one 1-rank run's per-step times: the step, its ClothAssembly and ClothSolve (s),
    its particles, mean implicit rows and mean KSP iterations per step."""
    if particles <= 0 or rows <= 0 or iterations <= 0:
        raise ValueError(f"calibrate needs particles, rows and iterations > 0 (got {particles}, {rows}, {iterations})")
    return Costs(particle=(step - assembly - solve) / particles, assembly=assembly / rows, sweep=solve / (rows * iterations))


@dataclass(frozen=True)
class Traffic:
    """What one rank communicates per step: messages and bytes it sends, all-reduces."""
    sends: float
    bytes: float
    reductions: float


def predict(costs, ranks, n_max, r_max, iterations, traffic, network, cores=None):
    """Seconds per step on the slowest rank, and its communication part, as (total, comm)."""
    share = max(1.0, ranks / cores) if cores else 1.0
    compute = share * (costs.particle * n_max + (costs.assembly + costs.sweep * iterations) * r_max)
    if ranks == 1:
        return compute, 0.0
    comm = traffic.sends * network.alpha + traffic.bytes / network.beta
    comm += traffic.reductions * network.alpha_reduce * math.ceil(math.log2(ranks))
    return compute + comm, comm


def part_grid(ranks):
    """The px x py grid of parts closest to square with px * py = ranks (px >= py)."""
    py = max(d for d in range(1, math.isqrt(ranks) + 1) if ranks % d == 0)
    return ranks // py, py


def boundary(n, ranks):
    """The largest part's cut boundary, in particles, of a square cloth of n particles cut into
    the part grid: up to two cut sides across each direction."""
    px, py = part_grid(ranks)
    side = math.sqrt(n)
    return min(2, px - 1) * side / py + min(2, py - 1) * side / px


def neighbours(ranks):
    """The parts the largest part exchanges with in the part grid (diagonal ones too: shear and
    bending springs reach them)."""
    px, py = part_grid(ranks)
    return (min(2, px - 1) + 1) * (min(2, py - 1) + 1) - 1


def project_traffic(measured, n_measured, ranks_measured, n, ranks):
    """The traffic of a rank of a cloth of n particles over `ranks`, from one measured on
    n_measured over ranks_measured: bytes scale with the part's cut boundary, messages with its
    neighbours; reductions stay the same counts (the same iterations)."""
    if ranks == 1:
        return Traffic(0.0, 0.0, measured.reductions)
    if ranks_measured == 1:
        raise ValueError("project_traffic needs traffic measured on more than one rank")
    sends = measured.sends * neighbours(ranks) / neighbours(ranks_measured)
    return Traffic(sends, measured.bytes * boundary(n, ranks) / boundary(n_measured, ranks_measured), measured.reductions)
