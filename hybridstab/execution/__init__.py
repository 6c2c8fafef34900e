"""Where a survey's tiles run: in this process, or on a dask.distributed cluster.

A survey is cut into tiles of points (:mod:`.tiles`); every point is
independent of the others and of the tiling, so a tile can run anywhere and the results do not
depend on where. :mod:`.tiles` cuts a survey into tiles, :mod:`.backends` runs tiles in this process (numba threads) or as dask tasks,
:mod:`.tasks` is what a dask worker runs (it rebuilds the problem from the canonical config text
and keeps it) and :mod:`.cluster` connects to a scheduler or starts a local cluster, as the
``execution:`` block of a config (:mod:`hybridstab.config.execution`) and the ``--scheduler`` /
``--cluster`` flags say.
dask is an optional extra (``pip install 'hybridstab[dask]'``): nothing here imports it until a
distributed run is asked for.
"""
