"""Pictures of a run: the cloth as lit faces (quads or triangles) in 3D, coloured by strain, by
implicit/explicit, by rank, by part of the rest mesh (layers), or plain, with its pinned particles and its colliders (when the file
has them); one frame as a PNG, or every output step as an animated GIF or a video.

Drawn with matplotlib's Agg canvas directly (no pyplot, no display, the user's backend left
alone)."""
import os
import shutil
import sys

import numpy as np
from matplotlib import colormaps, colors
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.figure import Figure
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from .results import ResultsError

COLORINGS = ("strain", "implicit", "rank", "layers", "plain")
# the per-particle datasets of /steps/NNNNNN that "implicit" and "rank" colour by
STEP_FIELD = {"implicit": "implicit", "rank": "rank"}

PLAIN = "#5b8fc9"
EXPLICIT, IMPLICIT = "#a9bfd3", "#e4572e"
LAYERS = ("#1f77b4", "#f2a900")  # blue and amber: apart in hue and in lightness, lit or not
LIGHT = np.array([-0.35, -0.8, 0.5]) / np.linalg.norm([-0.35, -0.8, 0.5])
AMBIENT = 0.35  # so that faces edge-on to the light still show their colour
MIN_STRAIN_SCALE = 1e-3  # a cloth at rest is drawn neutral, not on a scale of round-off


class FaceStrain:
    """Strain of each display face: the mean of (length / rest length - 1) over the structural
    springs along its edges (faces with none of them read 0; a triangle split from a quad has
    its diagonal, a shear spring, left out)."""

    def __init__(self, mesh):
        structural = mesh.springs[mesh.spring_family == 0]
        n = max(mesh.particles, 1)
        keys = edge_keys(structural[:, 0], structural[:, 1], n)
        order = np.argsort(keys)
        self.springs, sorted_keys = structural[order], keys[order]
        rest = mesh.rest_position
        self.rest = np.linalg.norm(rest[self.springs[:, 0]] - rest[self.springs[:, 1]], axis=1)
        q = mesh.faces
        edges = edge_keys(q, np.roll(q, -1, axis=1), n)  # (nf, size): edges 01, 12, ..., back to 0
        if len(sorted_keys):
            self.edge_spring = np.minimum(np.searchsorted(sorted_keys, edges), len(sorted_keys) - 1)
            self.found = sorted_keys[self.edge_spring] == edges
        else:
            self.edge_spring = np.zeros(edges.shape, dtype=int)
            self.found = np.zeros(edges.shape, dtype=bool)

    def __call__(self, positions):
        if not len(self.springs):
            return np.zeros(self.found.shape[0])
        lengths = np.linalg.norm(positions[self.springs[:, 0]] - positions[self.springs[:, 1]], axis=1)
        strain = lengths / self.rest - 1.0
        per_edge = np.where(self.found, strain[self.edge_spring], 0.0)
        count = self.found.sum(axis=1)
        return np.divide(per_edge.sum(axis=1), count, out=np.zeros(len(count)), where=count > 0)


QuadStrain = FaceStrain  # its name when every face was a quad


class FaceLayers:
    """Which of two halves of the rest mesh each display face belongs to, so that two layers of
    the cloth lying on each other show different colours and a crossing would show as one colour
    poking through the other. The rest mesh's bounding box is cut at its middle across one of its
    two longest axes, and a face is on the side where its centre lies at rest (a centre on the
    middle, to round-off, counts as before it). Which axis: the one that puts more of the frames'
    touching pairs on different sides (particles closer than a rest spacing, in the same cell of a
    grid of that size, that are not neighbours at rest), the longest when none touch or they tie
    (of equal sides, the first of x, y, z). A cloth folded across its middle (meshes/fold.yaml)
    touches across its longest axis; a twisted ribbon (twist.yaml) presses its two long edges
    together, across its shorter side; a fixed cut, or a checkerboard of both, would colour one of
    them in a way that hides the layers."""

    def __init__(self, mesh, frames=()):
        rest = mesh.rest_position
        faces = mesh.faces
        lower, upper = rest.min(axis=0), rest.max(axis=0)
        candidates = [int(a) for a in np.argsort(-(upper - lower), kind="stable")[:2]]
        middles = 0.5 * (lower + upper)
        counts = [0, 0]
        spacing = rest_spacing(mesh)
        if spacing > 0:
            for positions in frames:
                i, j = touching_pairs(positions, spacing)
                apart = np.linalg.norm(rest[i] - rest[j], axis=1) > 2.5 * spacing  # not a neighbour's neighbour
                i, j = i[apart], j[apart]
                for k, a in enumerate(candidates):
                    counts[k] += int(np.count_nonzero((rest[i, a] > middles[a]) != (rest[j, a] > middles[a])))
        self.axis = candidates[1] if counts[1] > counts[0] else candidates[0]
        self.middle = float(middles[self.axis])
        tolerance = 1e-9 * max(float((upper - lower).max()), 1e-300)
        centres = rest[faces].mean(axis=1)
        self.part = (centres[:, self.axis] > self.middle + tolerance).astype(int)

    def labels(self):
        """What the legend says each half is, in rest coordinates."""
        a = "xyz"[self.axis]
        return f"rest {a} < {self.middle:.3g} m", f"rest {a} > {self.middle:.3g} m"


def rest_spacing(mesh):
    """The shortest structural spring's rest length (0 without any)."""
    structural = mesh.springs[mesh.spring_family == 0]
    if not len(structural):
        return 0.0
    rest = mesh.rest_position
    return float(np.linalg.norm(rest[structural[:, 0]] - rest[structural[:, 1]], axis=1).min())


def touching_pairs(positions, distance):
    """Pairs (i, j) of particles closer than `distance` that share a cell of a grid of that size:
    most close pairs, found in about linear time (a statistic, not an exact search)."""
    cells = np.floor(positions / distance).astype(np.int64)
    cells -= cells.min(axis=0)
    span = cells.max(axis=0) + 1
    keys = (cells[:, 0] * span[1] + cells[:, 1]) * span[2] + cells[:, 2]
    order = np.argsort(keys, kind="stable")
    keys = keys[order]
    first, second = [], []
    for offset in range(1, len(order)):
        same = keys[offset:] == keys[:-offset]
        if not same.any():
            break
        first.append(order[:-offset][same])
        second.append(order[offset:][same])
    if not first:
        return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
    i, j = np.concatenate(first), np.concatenate(second)
    close = np.linalg.norm(positions[i] - positions[j], axis=1) < distance
    return i[close], j[close]


def edge_keys(a, b, n):
    """One integer per unordered pair of particles."""
    a, b = np.asarray(a, dtype=np.int64), np.asarray(b, dtype=np.int64)
    return np.minimum(a, b) * n + np.maximum(a, b)


def lit(rgba, corners):
    """Face colours dimmed by a fixed light (two-sided: cloth has no inside)."""
    if corners.shape[1] == 3:
        normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    else:  # the diagonals' cross product: a quad's mean normal, even when it is not flat
        normals = np.cross(corners[:, 2] - corners[:, 0], corners[:, 3] - corners[:, 1])
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)
    intensity = AMBIENT + (1 - AMBIENT) * np.abs(normals @ LIGHT)
    shaded = rgba.copy()
    shaded[:, :3] *= intensity[:, None]
    return shaded


def check_coloring(results, coloring):
    """A ResultsError naming what is missing if the file cannot be coloured this way."""
    if coloring not in COLORINGS:
        raise ValueError(f"colouring {coloring!r}: choose one of {', '.join(COLORINGS)}")
    field = STEP_FIELD.get(coloring)
    if field and not results.has_step_field(field):
        raise ResultsError(
            f"colouring by {coloring} needs the per-particle dataset '{field}' in every /steps/NNNNNN "
            f"group, which {results.path} lacks (written by an older hycloth?); "
            f"use strain or plain")


class FrameDrawer:
    """One figure, redrawn for each step asked for, with fixed limits and colour scale over the
    steps it will draw (so that a movie does not jump)."""

    def __init__(self, results, steps, coloring="strain", size=(1024, 768), dpi=100):
        check_coloring(results, coloring)
        self.results, self.coloring = results, coloring
        self.faces = results.mesh.faces
        self.strain = FaceStrain(results.mesh)
        self.figure = Figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
        FigureCanvasAgg(self.figure)
        self.ax = self.figure.add_subplot(projection="3d")
        frames = [results.positions(k) for k in steps]
        self.lower, self.upper = bounds(frames, results.colliders)
        self.norm = None
        if coloring == "strain":
            largest = max(float(np.abs(self.strain(x)).max(initial=0)) for x in frames)
            limit = max(largest, MIN_STRAIN_SCALE)
            self.norm = colors.Normalize(-limit, limit)
            self.cmap = colormaps["coolwarm"]
            self.figure.colorbar(ScalarMappable(self.norm, self.cmap), ax=self.ax, shrink=0.6, pad=0.08,
                                 label="strain (mean over a face's structural springs)")
        elif coloring == "rank":
            self.ranks = max(int(results.step_field("rank", k).max(initial=0)) for k in steps) + 1
            self.cmap = colormaps["tab10" if self.ranks <= 10 else "tab20"]
            self.ax.legend(handles=[Patch(color=self.cmap(r % self.cmap.N), label=f"rank {r}") for r in range(self.ranks)],
                           loc="upper left", fontsize="small")
        elif coloring == "implicit":
            self.ax.legend(handles=[Patch(color=EXPLICIT, label="explicit"), Patch(color=IMPLICIT, label="implicit")],
                           loc="upper left", fontsize="small")
        elif coloring == "layers":
            self.layers = FaceLayers(results.mesh, frames)
            self.ax.legend(handles=[Patch(color=c, label=t) for c, t in zip(LAYERS, self.layers.labels())],
                           loc="upper left", fontsize="small")

    def face_colors(self, step, positions):
        nq = len(self.faces)
        if self.coloring == "strain":
            return self.cmap(self.norm(self.strain(positions)))
        if self.coloring == "plain":
            return np.tile(colors.to_rgba(PLAIN), (nq, 1))
        if self.coloring == "layers":
            return colors.to_rgba_array(LAYERS)[self.layers.part]
        per_particle = self.results.step_field(STEP_FIELD[self.coloring], step).reshape(-1)
        corners = per_particle[self.faces]
        if self.coloring == "implicit":
            # a face is as implicit as the share of its corners that are
            share = (corners != 0).mean(axis=1)[:, None]
            return (1 - share) * colors.to_rgba(EXPLICIT) + share * np.array(colors.to_rgba(IMPLICIT))
        # rank: the rank owning most of the face's corners
        counts = (corners[:, :, None] == np.arange(self.ranks)).sum(axis=1)
        return self.cmap(counts.argmax(axis=1) % self.cmap.N)

    def draw(self, step):
        results, ax = self.results, self.ax
        positions = results.positions(step)
        # remove the previous frame's artists but keep the axes, the legend and the colour bar
        for artist in list(ax.collections) + list(ax.lines):
            artist.remove()
        corners = positions[self.faces]
        shaded = lit(self.face_colors(step, positions), corners)
        # edges in the face's own colour: no light seams between neighbouring faces
        faces = Poly3DCollection(corners, facecolors=shaded, edgecolors=shaded, linewidths=0.3)
        ax.add_collection3d(faces)
        pinned = positions[results.mesh.pinned]
        if len(pinned):
            ax.scatter(pinned[:, 0], pinned[:, 1], pinned[:, 2], color="black", s=14, depthshade=False)
        for name, collider in results.colliders.items():
            draw_collider(ax, name, collider, self.lower, self.upper)
        ax.set_xlim(self.lower[0], self.upper[0])
        ax.set_ylim(self.lower[1], self.upper[1])
        ax.set_zlim(self.lower[2], self.upper[2])
        ax.set_box_aspect(self.upper - self.lower)
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            axis.set_major_locator(MaxNLocator(4))  # a thin axis keeps its labels apart
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        ax.view_init(elev=18, azim=-62)
        ax.set_title(f"{os.path.basename(results.path)}: step {step}, t = {results.time(step):.4g} s ({self.coloring})")


def bounds(frames, colliders):
    """Axis limits holding every frame (and the centres of colliders), padded, none flat."""
    lower = np.min([x.min(axis=0) for x in frames], axis=0)
    upper = np.max([x.max(axis=0) for x in frames], axis=0)
    for collider in colliders.values():
        for key in ("center", "point"):
            if key in collider:
                p = np.asarray(collider[key], float).reshape(3)
                lower, upper = np.minimum(lower, p), np.maximum(upper, p)
    span = max(float((upper - lower).max()), 1e-6)
    pad = np.maximum(0.05 * span, 0.5 * (0.25 * span - (upper - lower)))  # flat cloth: give it depth
    return lower - pad, upper + pad


def draw_collider(ax, name, collider, lower, upper):
    """Spheres (center, radius), planes (point, normal) and triangle or quad meshes (vertices,
    faces): the schema docs/python.md describes. Anything else is named on stderr and skipped."""
    kind = str(collider.get("type", "")).lower()
    style = dict(color="#707070", alpha=0.55, linewidth=0)
    if kind == "sphere" and "center" in collider and "radius" in collider:
        c, r = np.asarray(collider["center"], float).reshape(3), float(np.asarray(collider["radius"]).reshape(-1)[0])
        u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 32), np.linspace(0, np.pi, 16))
        ax.plot_surface(c[0] + r * np.cos(u) * np.sin(v), c[1] + r * np.sin(u) * np.sin(v), c[2] + r * np.cos(v), **style)
    elif kind == "plane" and "point" in collider and "normal" in collider:
        p, n = np.asarray(collider["point"], float).reshape(3), np.asarray(collider["normal"], float).reshape(3)
        n = n / np.linalg.norm(n)
        a = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
        a /= np.linalg.norm(a)
        b = np.cross(n, a)
        half = 0.5 * float((upper - lower).max())
        square = [p + half * (sa * a + sb * b) for sa, sb in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        ax.add_collection3d(Poly3DCollection([square], facecolors=style["color"], alpha=style["alpha"]))
    elif kind == "mesh" and "vertices" in collider and "faces" in collider:
        vertices = np.asarray(collider["vertices"], float).reshape(-1, 3)
        ax.add_collection3d(Poly3DCollection(vertices[np.asarray(collider["faces"], int)],
                                             facecolors=style["color"], alpha=style["alpha"]))
    else:
        print(f"hycloth render: collider {name} (type {kind or 'unknown'}) is not one this renderer draws; skipped",
              file=sys.stderr)


def render_png(results, output, step=None, coloring="strain", size=(1024, 768), dpi=100):
    """Draws one output step (default the last) into a PNG; returns the step drawn."""
    step = results.resolve_step(step)
    drawer = FrameDrawer(results, [step], coloring, size, dpi)
    drawer.draw(step)
    drawer.figure.savefig(output, dpi=dpi, format="png")
    return step


def movie_writer(output, fps):
    """A matplotlib writer for the movie's file type, or a clear error if its encoder is missing."""
    from matplotlib import animation

    extension = os.path.splitext(output)[1].lower()
    if extension == ".gif":
        try:
            import PIL  # noqa: F401  (PillowWriter needs it)
        except ImportError:
            raise RuntimeError(f"{output}: an animated GIF needs Pillow (Debian: python3-pil), which is not installed") from None
        return animation.PillowWriter(fps=fps)
    if extension in (".mp4", ".mkv", ".mov", ".webm", ".avi"):
        if shutil.which("ffmpeg") is None:
            raise RuntimeError(f"{output}: a {extension} movie needs ffmpeg on PATH, which is not there "
                               f"(Debian: apt-get install ffmpeg); an animated GIF needs only Pillow: --movie out.gif")
        return animation.FFMpegWriter(fps=fps)
    raise ValueError(f"{output}: a movie is .gif (Pillow) or .mp4/.mkv/.mov/.webm/.avi (ffmpeg), not '{extension or 'no extension'}'")


def render_movie(results, output, coloring="strain", every=1, fps=10, size=(1024, 768), dpi=100):
    """Every `every`-th output step (and always the last) as frames of a GIF or a video; returns
    the number of frames."""
    if every < 1:
        raise ValueError(f"every must be at least 1, not {every}")
    steps = list(results.steps[::every])
    if steps[-1] != results.steps[-1]:
        steps.append(int(results.steps[-1]))
    writer = movie_writer(output, fps)
    drawer = FrameDrawer(results, steps, coloring, size, dpi)
    with writer.saving(drawer.figure, output, dpi):
        for step in steps:
            drawer.draw(step)
            writer.grab_frame()
    return len(steps)
