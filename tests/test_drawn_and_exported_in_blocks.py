"""Figures and tables of results too large to hold whole: a basin or value map draws one grid
point per cell at display resolution (the same pixels as the map of the result in memory) and
reads only the points it draws, counting the rest block by block; Parquet is written in row groups
and reads back as the table built whole; the refinement's source index is int32."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner
from matplotlib.collections import QuadMesh

import hybridstab as hs
from hybridstab.io.results import ResultPoints, open_survey
from hybridstab.outcomes import OUTCOME_NAMES
from hybridstab.plots import basin as basin_module
from hybridstab.plots.basin import DISPLAY_CELLS, basin_figure, result_figure
from hybridstab.plots.values import outcome_and_time_figure, value_figure
from hybridstab_cli.main import cli

from .conftest import PAPER_CONFIGS

DUFFING = PAPER_CONFIGS.parent / "examples" / "duffing_basins.yaml"
#: two targets, 33 x 33 points, some captured: the map splits captured by target
WELLS = {"grid.axes.x.n": 33, "grid.axes.v.n": 33, "integrator.t_max": 20.0}
#: a refined map of the linear band: inferred points veiled, without a time
REFINED = {"grid.axes.q1.n": 33, "grid.axes.q2.n": 33, "grid.refine": {"levels": 2}, "integrator.t_max": 30.0}


def evenly_spread(n: int, k: int) -> np.ndarray:
    """The indices nearest to k evenly spaced positions over 0 .. n - 1 (all of them when n <= k)."""
    return np.arange(n) if n <= k else np.unique(np.round(np.linspace(0, n - 1, k)).astype(np.int64))


def meshes(ax) -> list[np.ndarray]:
    return [np.ma.getdata(c.get_array()) for c in ax.collections if isinstance(c, QuadMesh)]


def pixels(fig) -> np.ndarray:
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba()).copy()


@pytest.fixture(scope="module", params=["wells", "refined"])
def stored(request, tmp_path_factory):
    """(the survey in memory, the path of its result file)."""
    config, sets = (DUFFING, WELLS) if request.param == "wells" else (PAPER_CONFIGS / "double_pendulum_linear.yaml",
                                                                       REFINED)
    result = hs.survey(config, set=sets, threads=1, progress=False)
    return result, result.save(tmp_path_factory.mktemp("drawn") / f"{request.param}.h5")


def test_a_map_finer_than_the_display_shows_one_grid_point_per_cell():
    """Each cell of a 2-D map over 2500 x 7 points holds the code of the grid point nearest to
    1024 evenly spaced positions along the long axis (every point along the short one); a 3-D grid's
    panels the same at their slices; the legend counts every point."""
    rng = np.random.default_rng(5)
    outcome = rng.integers(0, 4, size=(2500, 7)).astype(np.int8)
    fig = basin_figure(outcome, {"x": np.linspace(0, 1, 2500), "y": np.linspace(0, 1, 7)})
    drawn, = meshes(fig.axes[0])
    np.testing.assert_array_equal(drawn, outcome[evenly_spread(2500, DISPLAY_CELLS)].T)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels[:4] == [f"{name} ({int(c)})" for name, c in zip(OUTCOME_NAMES, np.bincount(outcome.ravel()))]
    cube = rng.integers(0, 4, size=(1100, 5, 9)).astype(np.int8)
    fig = basin_figure(cube, {"x": np.arange(1100.0), "y": np.arange(5.0), "z": np.arange(9.0)})
    for ax, k in zip(fig.axes, (0, 3, 5, 8)):                    # four slices, evenly spread over z
        np.testing.assert_array_equal(meshes(ax)[0], cube[evenly_spread(1100, DISPLAY_CELLS), :, k].T)


def test_a_map_no_finer_than_the_display_shows_every_point():
    outcome = np.random.default_rng(6).integers(0, 4, size=(DISPLAY_CELLS, 30)).astype(np.int8)
    drawn, = meshes(basin_figure(outcome, {"x": np.arange(float(DISPLAY_CELLS)), "y": np.arange(30.0)}).axes[0])
    np.testing.assert_array_equal(drawn, outcome.T)


def test_the_map_of_a_stored_result_has_the_pixels_of_the_map_in_memory(stored):
    memory, path = stored
    result = open_survey(path)
    assert np.array_equal(pixels(result_figure(result)), pixels(result_figure(memory)))
    assert np.array_equal(pixels(value_figure(result, "switches")), pixels(value_figure(memory, "switches")))
    assert np.array_equal(pixels(outcome_and_time_figure(result)), pixels(outcome_and_time_figure(memory)))


def test_a_stored_map_reads_only_the_rows_it_draws_and_keeps_nothing(stored, monkeypatch):
    """With a display of 8 cells a side and slabs of one row, the maps of a 33 x 33 result read
    their drawn values from the 8 drawn rows alone (the counts, colour scale and grey points
    from every point, block by block), keep no field of the grid, and draw the stored values at
    the drawn points."""
    memory, path = stored
    monkeypatch.setattr(basin_module, "DISPLAY_CELLS", 8)
    monkeypatch.setattr("hybridstab.points.BLOCK_POINTS", 33)
    reads = []
    read = ResultPoints.read

    def logged(self, name, start, stop):
        reads.append((name, start, stop))
        return read(self, name, start, stop)

    monkeypatch.setattr(ResultPoints, "read", logged)
    result = open_survey(path)
    fig = outcome_and_time_figure(result)
    value_figure(result, "switches")
    rows = evenly_spread(33, 8)
    row_reads = {(name, start // 33) for name, start, stop in reads if stop - start == 33}
    drawn = ("outcome", "time_to_capture", "switches") + (("target",) if len(memory.target_names) > 1 else ())
    assert row_reads == {(name, r) for name in drawn for r in rows}
    assert all(stop - start in (33, 33 * 33) for _, start, stop in reads)
    assert result.points._kept == {}
    codes, times = meshes(fig.axes[0])[0], meshes(fig.axes[1])[0]
    at = np.ix_(rows, rows)
    expected_codes = memory.outcome
    if len(memory.target_names) > 1:              # captured by the first or the second, then the others
        expected_codes = np.where(memory.outcome == 0, memory.target_index, memory.outcome.astype(np.int64) + 1)
    np.testing.assert_array_equal(codes, expected_codes[at].T)
    time = np.where(memory.refine.computed, memory.time_to_capture, np.nan) if memory.refine else memory.time_to_capture
    np.testing.assert_array_equal(times, np.where(time > 0, time, np.nan)[at].T)


def test_parquet_is_written_in_row_groups_and_reads_back_as_the_whole_table(stored, tmp_path):
    import pyarrow.parquet as pq

    from hybridstab.io.frames import to_dataframe, write_points_parquet

    _, path = stored
    result = open_survey(path)
    to_dataframe(result).to_parquet(tmp_path / "whole.parquet", index=False)
    assert write_points_parquet(result, tmp_path / "blocks.parquet", block=100) == (result.points.size,
                                                                                     len(to_dataframe(result).columns))
    assert pq.ParquetFile(tmp_path / "blocks.parquet").num_row_groups == -(-result.points.size // 100)
    whole = pq.read_table(tmp_path / "whole.parquet")
    assert pq.read_table(tmp_path / "blocks.parquet").equals(whole)
    res = CliRunner().invoke(cli, ["export", str(path), "--parquet", str(tmp_path / "cli.parquet")])
    assert res.exit_code == 0, res.output
    assert pq.read_table(tmp_path / "cli.parquet").equals(whole)


def test_the_refinement_keeps_its_source_index_as_int32_and_spreads_as_int64_does():
    from hybridstab.refine import index_dtype, refine

    shape = (33, 17)
    rng = np.random.default_rng(7)
    truth = (np.add.outer(np.linspace(-1, 1, 33), np.linspace(-1, 1, 17) ** 2) > 0.1).astype(np.int16)
    refined = refine(shape, 2, lambda k, indices: True, lambda indices: truth.reshape(-1)[indices])
    assert refined.source.dtype == np.int32 and index_dtype(2 ** 31) == np.int64
    values = rng.normal(size=truth.size)
    np.testing.assert_array_equal(refined.spread(values), values[refined.source.astype(np.int64)])
    computed = np.flatnonzero(refined.computed.reshape(-1))
    assert np.array_equal(refined.source.reshape(-1)[computed], computed)
