"""spec_store on a disk that takes no more: the write is refused as unavailable (503 with its
retry time at the gateway), its log says so in one line, nothing is stored, reads go on, and
the same write succeeds once there is room again. It was an internal error (500 "the service
failed") with a traceback in spec_store's log and another in the learner's.

The disk refuses writes to the spec_store process alone: a file size limit (``RLIMIT_FSIZE``)
makes every write past it fail with ``EFBIG``, which SQLite reports as ``disk I/O error`` (a
full disk: ``database or disk is full``, a read-only one: ``attempt to write a readonly
database``; the same path). Python ignores the ``SIGXFSZ`` that would end the process.
"""

from __future__ import annotations

import resource

import numpy as np
import pytest

from shared.contracts import ops
from shared.contracts import store as st
from shared.contracts.common import GridMsg
from shared.errors import NotFound, Unavailable
from shared.maps.grid import OccupancyGrid
from tests.integration.conftest import Fleet, store_site


def test_a_full_disk_is_unavailable_in_one_line_and_stores_nothing(fleet: Fleet) -> None:
    store = fleet.spec_store()
    store_site(fleet)
    data = fleet.tmp / "data"
    assert store.log_path is not None
    written = max(p.stat().st_size for p in [*data.glob("prefleet.sqlite3*"), store.log_path])
    cells = np.random.default_rng(5).choice(np.array([0, 100], dtype=np.int8), size=(700, 700))
    big = GridMsg.of(OccupancyGrid(cells, 0.05, (0.0, 0.0), (), "big"))
    room = written + 64 * 1024  # what is written already, then 64 KiB more: the 490 kB map does not fit
    unlimited = resource.RLIM_INFINITY
    resource.prlimit(store.popen.pid, resource.RLIMIT_FSIZE, (room, unlimited))  # the soft limit: undone below
    call = fleet.call()
    try:
        with pytest.raises(Unavailable) as full:
            call(ops.MAP_PUT, st.MapPut(map=big))
        assert full.value.message == "spec_store's database (disk I/O error) is unavailable; retry in 5 s"
        assert full.value.retry_after_s == 5
        log = store.log_path.read_text()
        said = [line for line in log.splitlines() if "disk I/O error" in line]
        assert "Traceback" not in log and len(said) == 1, log
        db = data / "prefleet.sqlite3"
        assert said[0].endswith(f"spec_store: map/put: cannot use {db}: disk I/O error (nothing was written)")
        assert call(ops.SPEC_GET, st.SpecGet(spec_id="wh")).version == 1  # reads are served meanwhile
    finally:
        resource.prlimit(store.popen.pid, resource.RLIMIT_FSIZE, (unlimited, unlimited))
    h = big.grid().content_hash()
    with pytest.raises(NotFound):  # nothing of the refused map was stored
        call(ops.MAP_GET, st.MapGet(map_hash=h))
    assert call(ops.MAP_PUT, st.MapPut(map=big)).created  # room again: the same write succeeds
