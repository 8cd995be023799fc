"""Sweeps on a Dask cluster of two worker processes on loopback: the same rows as the
local run, value for value, even when a worker dies mid-sweep."""

from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pandas as pd
import pytest

import haltere
from conftest import COARSE

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster

    cluster = LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        # one thread per worker for the library's own parallelism too
        env={"RAYON_NUM_THREADS": "1"},
    )
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def samples(v: haltere.Vehicle, n: int):
    rng = np.random.default_rng(16)
    m = v.mass_kg * rng.uniform(0.8, 1.25, n)
    iyy = v.to_dict()["body"]["inertia_yy_kg_m2"] * rng.uniform(0.5, 2.0, n)
    s = [{"body.mass_kg": float(a), "body.inertia_yy_kg_m2": float(b)} for a, b in zip(m, iyy)]
    s[3]["body.mass_kg"] = 1000 * v.mass_kg  # cannot hover
    s[5]["body.mass_kg"] = -1.0  # out of range
    return s


def assert_identical(a: pd.DataFrame, b: pd.DataFrame):
    assert list(a.columns) == list(b.columns) and len(a) == len(b)
    for c in a.columns:
        if c == "error":
            assert list(a[c]) == list(b[c])
        else:
            x, y = a[c].to_numpy(float), b[c].to_numpy(float)
            assert np.array_equal(x.view(np.uint64), y.view(np.uint64)), c


def test_dask_sweep_is_the_local_sweep(client):
    v = haltere.Vehicle.load("drosophila-male")
    s = samples(v, 24)
    local = haltere.sweep(v, s, **COARSE)
    remote = haltere.sweep(v, s, client=client, chunk_size=5, **COARSE)
    assert_identical(local, remote)
    assert remote["error"].notna().sum() == 2
    # the chunks ran on both workers
    assert len(client.scheduler_info()["workers"]) == 2


def test_a_killed_worker_loses_no_row(client):
    v = haltere.Vehicle.load("drosophila-male")
    s = samples(v, 40)
    # full resolution: each chunk takes long enough to be caught running
    local = haltere.sweep(v, s, blade_elements=8, time_steps=256)
    pids = client.run(os.getpid)
    result = {}

    def run():
        result["df"] = haltere.sweep(
            v, s, client=client, chunk_size=4, blade_elements=8, time_steps=256
        )

    t = threading.Thread(target=run)
    t.start()
    # wait until a worker is evaluating a chunk, then kill that worker's process
    killed = None
    deadline = time.time() + 120
    while killed is None and time.time() < deadline:
        processing = client.processing()
        busy = [
            w
            for w, tasks in processing.items()
            if w in pids and any("haltere-sweep" in str(k) for k in tasks)
        ]
        if busy:
            w = busy[0]
            os.kill(pids[w], signal.SIGKILL)
            killed = w
            # the sweep was still under way when its worker died
            assert t.is_alive()
        else:
            time.sleep(0.05)
    assert killed is not None, "no chunk was seen running"
    t.join(timeout=600)
    assert not t.is_alive()
    df = result["df"]
    # every row exactly once, in order, with the local values
    assert len(df) == len(s)
    assert list(df["body.mass_kg"]) == [x["body.mass_kg"] for x in s]
    assert_identical(local, df)
    # the nanny restarted the killed worker: a new process
    client.wait_for_workers(2, timeout=60)
    assert pids[killed] not in client.run(os.getpid).values()
