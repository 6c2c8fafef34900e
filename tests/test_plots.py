"""Basin maps: files written atomically as valid PNGs, legends with counts, categorical colours."""

from __future__ import annotations

import os

import matplotlib.image as mpimg
import numpy as np
import pytest
from matplotlib.collections import QuadMesh
from matplotlib.colors import to_rgba

from hybridstab.io import atomic
from hybridstab.outcomes import OUTCOME_NAMES
from hybridstab.plots.basin import basin_figure, cell_edges, plot_basin
from hybridstab.plots.style import OUTCOME_COLORS

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
UNITS = {"q1": "rad", "q2": "rad", "p1": "rad/s", "p2": "rad/s"}
TARGET = {"q1": np.pi, "q2": np.pi, "p1": 0.0, "p2": 0.0}


def _synthetic(ndim, n=9, seed=0):
    """A small grid over (q1, q2[, p1[, p2]]) with a captured diagonal band, rest escaped,
    a few bounded; diverged deliberately absent (count 0 must still be listed)."""
    rng = np.random.default_rng(seed)
    names = ["q1", "q2", "p1", "p2"][:ndim]
    shape = [n, n - 2, 5, 3][:ndim]
    ranges = {"q1": (2.5, 3.7), "q2": (2.5, 3.7), "p1": (-0.2, 0.2), "p2": (-0.1, 0.1)}
    axes = {k: np.linspace(*ranges[k], s) for k, s in zip(names, shape)}
    grids = np.meshgrid(*axes.values(), indexing="ij")
    out = np.full(shape, 2, dtype=np.int8)
    if ndim == 1:
        out[np.abs(grids[0] - np.pi) < 0.2] = 0
    else:
        out[np.abs(grids[0] - grids[1]) < 0.2] = 0
    flat = out.reshape(-1)
    flat[rng.choice(flat.size, size=max(1, flat.size // 10), replace=False)] = 1
    return out, axes


def _legend_labels(fig):
    assert len(fig.legends) == 1
    return [t.get_text() for t in fig.legends[0].get_texts()]


def _meshes(fig):
    return [c for ax in fig.axes for c in ax.collections if isinstance(c, QuadMesh)]


def _expected_rgba(codes, names=OUTCOME_NAMES):
    return np.array([to_rgba(OUTCOME_COLORS[names[c]]) for c in np.ravel(codes)])


# --------------------------------------------------------------------------------------------
# files
# --------------------------------------------------------------------------------------------

def _shown(out):
    """The cells a basin map draws: all of a 1-D or 2-D grid; of a 3-D or 4-D one the slices at
    the third axis's indices 0, 1, 3, 4 (5 values) and the fourth's middle index."""
    if out.ndim <= 2:
        return out
    if out.ndim == 4:
        out = out[..., out.shape[3] // 2]
    return out[:, :, [0, 1, 3, 4]]


@pytest.mark.parametrize("ndim", [1, 2, 3, 4])
def test_plot_basin_writes_a_valid_png(tmp_path, ndim):
    """The written PNG shows each outcome's colour on the share of the map its cells have (the
    grid is evenly spaced, so every cell covers the same number of pixels)."""
    out, axes = _synthetic(ndim)
    path = tmp_path / f"basin{ndim}d.png"
    fixed = {k: 0.0 for k in ["q1", "q2", "p1", "p2"] if k not in axes}
    got = plot_basin(path, out, axes, units=UNITS, target=TARGET, title=f"test {ndim}d",
                     captured_fraction=float(np.mean(out == 0)), fixed=fixed)
    assert got == path
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[2] in (3, 4)
    if ndim == 1:
        assert img.shape[1] > 2 * img.shape[0]  # a strip
    pixels = np.array([np.count_nonzero(np.all(np.abs(img[..., :3] - to_rgba(OUTCOME_COLORS[name])[:3]) <= 1.5 / 255,
                                                axis=-1)) for name in OUTCOME_NAMES])
    cells = np.bincount(_shown(out).ravel(), minlength=4)
    np.testing.assert_allclose(pixels / pixels.sum(), cells / cells.sum(), atol=0.004)
    # nothing but the result left in the directory (the temporary file was moved into place)
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]
    assert (os.stat(path).st_mode & 0o444) == 0o444


def test_plot_basin_replaces_atomically_and_cleans_up_on_failure(tmp_path, monkeypatch):
    out, axes = _synthetic(2)
    path = tmp_path / "basin.png"
    path.write_bytes(b"old")
    plot_basin(path, out, axes)
    assert path.read_bytes()[:8] == PNG_SIGNATURE

    before = path.read_bytes()

    def boom(src, dst):
        raise OSError("simulated failure")

    monkeypatch.setattr(atomic.os, "replace", boom)     # the one atomic writer every figure goes through
    with pytest.raises(OSError, match="simulated"):
        plot_basin(path, out, axes, title="second")
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]


def test_plot_basin_accepts_str_path_and_creates_directory(tmp_path):
    out, axes = _synthetic(2)
    got = plot_basin(str(tmp_path / "sub" / "b.png"), out, axes)
    assert got == tmp_path / "sub" / "b.png" and got.is_file()


# --------------------------------------------------------------------------------------------
# legend, titles, labels
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("ndim", [1, 2, 3, 4])
def test_legend_lists_every_outcome_with_its_count(ndim):
    out, axes = _synthetic(ndim)
    fig = basin_figure(out, axes, units=UNITS, target=TARGET)
    labels = _legend_labels(fig)
    counts = np.bincount(out.ravel(), minlength=4)
    assert counts[3] == 0  # diverged absent from the data ...
    expected = [f"{name} ({counts[i]})" for i, name in enumerate(OUTCOME_NAMES)]
    assert labels[:4] == expected  # ... and listed anyway, with count 0
    assert "diverged (0)" in labels
    assert any(lab.startswith("target") for lab in labels[4:])


def test_title_has_captured_fraction_and_point_count_and_fixed_subtitle():
    out, axes = _synthetic(2)
    fig = basin_figure(out, axes, units=UNITS, title="double_pendulum_linear",
                       captured_fraction=0.032, fixed={"p1": 0.0, "p2": 0.0})
    assert fig.get_suptitle() == f"double_pendulum_linear — captured 3.2% of {out.size} points"
    ax = fig.axes[0]
    assert ax.get_title() == "fixed: p1 = 0 rad/s, p2 = 0 rad/s"
    assert ax.get_xlabel() == "q1 [rad]" and ax.get_ylabel() == "q2 [rad]"


def test_labels_without_units_and_aspect():
    out, axes = _synthetic(2)
    # no units known: plain names, automatic aspect
    ax = basin_figure(out, axes).axes[0]
    assert ax.get_xlabel() == "q1" and ax.get_ylabel() == "q2"
    assert ax.get_aspect() == "auto"
    # shared unit: equal aspect
    ax = basin_figure(out, axes, units=UNITS).axes[0]
    assert ax.get_aspect() == 1.0
    # empty (shared) unit: label without brackets, still equal aspect
    ax = basin_figure(out, {"x1": axes["q1"], "x2": axes["q2"]}, units={"x1": "", "x2": ""}).axes[0]
    assert ax.get_xlabel() == "x1" and ax.get_aspect() == 1.0
    # different units: automatic aspect
    ax = basin_figure(out, {"q1": axes["q1"], "p1": axes["q2"]}, units=UNITS).axes[0]
    assert ax.get_aspect() == "auto" and ax.get_ylabel() == "p1 [rad/s]"


def test_small_multiples_slice_titles():
    out, axes = _synthetic(3)  # p1 has 5 values -> 4 evenly spaced slices: indices 0, 1, 3, 4
    fig = basin_figure(out, axes, units=UNITS)
    titles = [ax.get_title() for ax in fig.axes]
    p1 = axes["p1"]
    assert titles == [f"p1 = {p1[i]:.4g} rad/s" for i in (0, 1, 3, 4)]
    assert len(_meshes(fig)) == 4

    out4, axes4 = _synthetic(4)  # p2 has 3 values -> its middle one, 0
    titles4 = [ax.get_title() for ax in basin_figure(out4, axes4, units=UNITS).axes]
    assert len(titles4) == 4 and all(t.endswith("p2 = 0 rad/s") for t in titles4)

    # a linspace that misses 0 by rounding is labelled 0, not 1.388e-17
    fig = basin_figure(out, {**axes, "p1": np.array([-0.1, 1.4e-17, 0.1, 0.2, 0.3])}, units=UNITS)
    assert "p1 = 0 rad/s" in [ax.get_title() for ax in fig.axes]

    short, short_axes = out[:, :, :2], {**axes, "p1": axes["p1"][:2]}
    assert len(basin_figure(short, short_axes).axes) == 2


def test_target_marked_only_where_it_lies_and_as_projection_elsewhere():
    out, axes = _synthetic(2)
    labels = _legend_labels(basin_figure(out, axes, target=TARGET, fixed={"p1": 0.0, "p2": 0.0}))
    assert labels[-1] == "target"
    labels = _legend_labels(basin_figure(out, axes, target=TARGET, fixed={"p1": 0.5, "p2": 0.0}))
    assert labels[-1] == "target (projection)"
    # outside the plotted range: no marker, no legend entry
    labels = _legend_labels(basin_figure(out, axes, target={"q1": 0.0, "q2": 0.0}))
    assert labels == [lab for lab in labels if not lab.startswith("target")]
    # target without the plotted coordinates: no marker
    assert len(_legend_labels(basin_figure(out, axes, target={"p1": 0.0}))) == 4
    # 3-D: p1 = 0 is the middle value, not among the 4 slices shown -> projection only
    out3, axes3 = _synthetic(3)
    assert _legend_labels(basin_figure(out3, axes3, target=TARGET))[-1] == "target (projection)"
    fig3 = basin_figure(out3, {**axes3, "p1": np.array([-0.3, 0.0, 0.05, 0.1, 0.3])}, target=TARGET)
    assert _legend_labels(fig3)[-2:] == ["target", "target (projection)"]


# --------------------------------------------------------------------------------------------
# colours and geometry
# --------------------------------------------------------------------------------------------

def test_cell_edges_center_cells_on_grid_points():
    np.testing.assert_allclose(cell_edges([0.0, 1.0, 2.0]), [-0.5, 0.5, 1.5, 2.5])
    e = cell_edges([0.0, 1.0, 3.0])
    np.testing.assert_allclose(e, [-0.5, 0.5, 2.0, 4.0])
    v = np.array([0.0, 1.0, 3.0])
    np.testing.assert_allclose(0.5 * (e[1:] + e[:-1])[[0, 2]], v[[0, 2]])
    assert len(cell_edges([2.0])) == 2 and np.mean(cell_edges([2.0])) == 2.0


@pytest.mark.parametrize("ndim", [1, 2, 3])
def test_cell_colours_follow_the_categorical_map(ndim):
    out, axes = _synthetic(ndim)
    out = out.copy()
    out.reshape(-1)[-1] = 3  # every outcome present at least once
    fig = basin_figure(out, axes)
    fig.canvas.draw()
    meshes = _meshes(fig)
    if ndim == 1:
        (mesh,) = meshes
        np.testing.assert_array_equal(mesh.get_array().reshape(-1), out)
        np.testing.assert_allclose(mesh.get_facecolors(), _expected_rgba(out))
    elif ndim == 2:
        (mesh,) = meshes
        # pcolormesh takes C[y, x]: cells are stored row by row of the second axis
        np.testing.assert_array_equal(np.asarray(mesh.get_array()).reshape(out.T.shape), out.T)
        np.testing.assert_allclose(mesh.get_facecolors(), _expected_rgba(out.T))
    else:
        idx = [0, 1, 3, 4]
        assert len(meshes) == len(idx)
        for mesh, i in zip(meshes, idx):
            np.testing.assert_allclose(mesh.get_facecolors(), _expected_rgba(out[:, :, i].T))


def test_rendered_pixels_at_cell_centres_have_the_outcome_colour():
    """Sample the rendered image itself: the cell at grid point (q1_i, q2_j) shows outcome[i, j]."""
    q1 = np.array([2.5, 2.8, 3.1, 3.4])
    q2 = np.array([2.6, 3.0, 3.4])
    out = np.array([[0, 1, 2], [3, 0, 1], [2, 3, 0], [1, 2, 3]], dtype=np.int8)
    fig = basin_figure(out, {"q1": q1, "q2": q2}, units=UNITS)
    fig.canvas.draw()
    buf = np.asarray(fig.canvas.buffer_rgba())
    height = buf.shape[0]
    ax = fig.axes[0]
    for i, x in enumerate(q1):
        for j, y in enumerate(q2):
            px, py = ax.transData.transform((x, y))
            rgba = buf[int(round(height - py)), int(round(px))] / 255.0
            np.testing.assert_allclose(rgba, to_rgba(OUTCOME_COLORS[OUTCOME_NAMES[out[i, j]]]),
                                       atol=2.5 / 255)


def test_colours_are_distinct_and_fixed_per_outcome():
    rgba = [to_rgba(OUTCOME_COLORS[n]) for n in OUTCOME_NAMES]
    assert len(set(rgba)) == 4
    # also distinguishable without hue: luminance differs between every pair
    lum = [0.2126 * r + 0.7152 * g + 0.0722 * b for r, g, b, _ in rgba]
    assert min(abs(a - b) for k, a in enumerate(lum) for b in lum[k + 1:]) > 0.05


def test_custom_outcome_names_get_colours_and_legend():
    out = np.array([[0, 1], [1, 0]], dtype=np.int8)
    fig = basin_figure(out, {"a": [0.0, 1.0], "b": [0.0, 1.0]}, outcome_names=("captured", "other"))
    assert _legend_labels(fig) == ["captured (2)", "other (2)"]


# --------------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("outcome, axes, match", [
    (np.zeros((3, 4), np.int8), {"q1": np.arange(3.0)}, "axes"),
    (np.zeros((3, 4), np.int8), {"q1": np.arange(3.0), "q2": np.arange(5.0)}, "q2"),
    (np.full((2, 2), 4, np.int8), {"q1": [0.0, 1.0], "q2": [0.0, 1.0]}, "0..3"),
    (np.zeros((2, 2), float), {"q1": [0.0, 1.0], "q2": [0.0, 1.0]}, "integer"),
    (np.zeros((1,) * 5, np.int8), {k: [0.0] for k in "abcde"}, "1 to 4"),
])
def test_bad_input_is_rejected(outcome, axes, match):
    with pytest.raises(ValueError, match=match):
        basin_figure(outcome, axes)
