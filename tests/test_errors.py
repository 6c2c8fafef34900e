"""The two families of the library's errors and the exit codes the command line gives them:
bad input exits 2, a run that cannot go on (a held lock, a lost cluster) or an I/O failure exits 1."""

from __future__ import annotations

import errno

import pytest

from hybridstab import errors
from hybridstab.io.atomic import ResultExistsError
from hybridstab.io.stored import StoredResultError
from hybridstab_cli.common import describe_failure


@pytest.mark.parametrize("exc, kind, code", [
    (errors.ConfigError("bad key"), "config", 2),
    (StoredResultError("bad file"), "config", 2),
    (ResultExistsError("x.h5 already exists"), "exists", 2),
    (errors.RunLockedError("x.h5 is in use"), "locked", 1),
    (errors.ClusterLostError("a tile killed every worker"), "cluster", 1),
    (OSError(errno.ENOSPC, "No space left on device", "x.h5"), "io", 1),
])
def test_each_error_family_has_its_exit_code(exc, kind, code):
    got = describe_failure(exc)
    assert got is not None and got[0] == kind and got[2] == code and str(exc.args[-1] if kind == "io" else exc) in got[1]


def test_other_exceptions_are_bugs_not_reported_as_errors():
    """A ValueError or FileExistsError of other code is not dressed up as bad input: its traceback shows."""
    assert describe_failure(ValueError("boom")) is None
    assert describe_failure(FileExistsError("not ours")) is None
    assert describe_failure(KeyError("k")) is None


def test_a_tile_that_kills_every_worker_is_a_lost_cluster():
    """dask's KilledWorker (a tile that killed each worker it was given) is a ClusterLostError (exit 1)."""
    distributed = pytest.importorskip("distributed")
    from hybridstab.execution.backends import TileJob, _tile_result

    class Failed:
        def result(self):
            raise distributed.KilledWorker("task", "worker", 3)

    job = TileJob(problem=None, design=None, config_yaml="", name="x")
    with pytest.raises(errors.ClusterLostError, match="killed every worker"):
        _tile_result(Failed(), job, (0, 4))


def test_a_key_with_a_newline_is_named_on_one_line():
    from hybridstab.config import experiment_from_mapping
    from .conftest import linear_tree

    tree = linear_tree()
    tree["grid"]["fixed"] = {"\n": 0.5}
    with pytest.raises(errors.ConfigError) as caught:
        experiment_from_mapping(tree)
    text = str(caught.value)
    assert "\n" not in text and "fixed.\\n" in text and "not a state coordinate" in text
