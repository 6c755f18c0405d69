"""reglab sweep on Ray: a local cluster of two nodes gives the local executor's rows exactly."""

from __future__ import annotations

import sys

import pytest

import reglab
from reglab.sweeps.study import sweep

ray = pytest.importorskip("ray", reason="the reglab[ray] extra is not installed")

GRID = {"kp": (8.0, 32.0, 4)}


@pytest.fixture(scope="module")
def two_node_cluster():
    from ray.cluster_utils import Cluster

    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    try:
        yield cluster
    finally:
        if ray.is_initialized():
            ray.shutdown()
        cluster.shutdown()


def test_a_two_node_cluster_gives_the_local_executors_rows(two_node_cluster):
    local = sweep("dc_motor", grid=GRID, seeds=2)
    # Chunks of two members: four tasks over the two nodes' two CPUs.
    remote = sweep("dc_motor", grid=GRID, seeds=2, executor="ray", address=two_node_cluster.address, workers=2, chunk=2)
    assert remote.rows == local.rows
    assert remote.executor == "ray"
    # reglab connected to the cluster and disconnected after; the cluster's two nodes are still up.
    assert not ray.is_initialized()
    ray.init(address=two_node_cluster.address)
    try:
        assert sum(node["Alive"] for node in ray.nodes()) == 2
    finally:
        ray.shutdown()


def test_without_ray_the_executor_says_how_to_get_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray now raises ImportError
    with pytest.raises(reglab.ReglabError, match=r"pip install 'reglab\[ray\]'"):
        sweep("dc_motor", executor="ray")


def test_an_unreachable_cluster_is_one_line():
    with pytest.raises(reglab.ReglabError, match=r"could not start or reach the Ray cluster at '127\.0\.0\.1:1'"):
        sweep("dc_motor", executor="ray", address="127.0.0.1:1")
