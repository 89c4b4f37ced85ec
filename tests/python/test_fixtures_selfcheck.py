"""Self-check of the start_nodes fixture with fake node binaries (rclpy scripts),
so that the fixture's launch, parameter, log and teardown paths are proven before
the Rust nodes exist."""

from __future__ import annotations

import json
import os
import sys
import textwrap
from pathlib import Path

import pytest
from std_msgs.msg import String

import vantage_testlib as vtl

FAKE_NODE = textwrap.dedent(
    """\
    #!{python}
    # Fake node for the fixture self-check: a ROS node named after the binary
    # that publishes its parameters (latched) as JSON on /<name>/params.
    import json, os, signal, sys
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    name = os.path.basename(sys.argv[0])
    mode = os.environ.get("FAKE_NODE_MODE_" + name, "normal")
    if mode == "crash":
        print("fake " + name + ": crashing on purpose", file=sys.stderr)
        sys.exit(3)
    if mode == "stubborn":
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    rclpy.init(args=sys.argv)
    node = Node(name, automatically_declare_parameters_from_overrides=True)
    if mode == "stubborn":  # rclpy.init installed its own SIGINT handler
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub = node.create_publisher(String, "/" + name + "/params", qos)
    params = {{p.name: p.value for p in node._parameters.values() 
              if p.name not in ("use_sim_time", "start_type_description_service")}}
    pub.publish(String(data=json.dumps(params, sort_keys=True)))
    print("fake " + name + " up, domain " + os.environ.get("ROS_DOMAIN_ID", "?"), file=sys.stderr)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    print("fake " + name + " stopping", file=sys.stderr)
    sys.exit(0)
    """
)


@pytest.fixture
def fake_bin(tmp_path) -> Path:
    d = tmp_path / "bin"
    d.mkdir()
    for name in ("camera_sim", "stitcher"):
        p = d / name
        p.write_text(FAKE_NODE.format(python=sys.executable))
        p.chmod(0o755)
    params = tmp_path / "vantage.yaml"
    params.write_text(
        "/camera_sim:\n  ros__parameters:\n    fps: 5\n    object: glass\n"
        "/stitcher:\n  ros__parameters:\n    voxel_size: 0.002\n"
    )
    return d


def test_missing_binary_fails_clearly(start_nodes, tmp_path):
    with pytest.raises(pytest.fail.Exception, match=r"node binaries missing .*\['camera_sim'\].*cargo build --release"):
        start_nodes(["camera_sim"], bin_dir=tmp_path / "nowhere")


def test_start_nodes_params_graph_and_clean_stop(
    start_nodes, fake_bin, rclpy_node, rclpy_executor, wait_for, ros_domain
):
    nodes = start_nodes(
        ["camera_sim", "stitcher"],
        params_overrides={"camera_sim": {"fps": 7, "noise": [0.1, 0.2]}},
        bin_dir=fake_bin,
        params_file=fake_bin.parent / "vantage.yaml",
    )
    assert nodes.domain == ros_domain
    nodes.wait_in_graph(rclpy_executor, rclpy_node, timeout=30.0)

    got = {}
    for name in nodes.names:
        rclpy_node.create_subscription(
            String, f"/{name}/params", lambda m, n=name: got.setdefault(n, json.loads(m.data)), vtl.QOS_LATCHED
        )
    wait_for(lambda: len(got) == 2, timeout=15.0, desc="both fake nodes' params")
    assert got["camera_sim"] == {"fps": 7, "noise": [0.1, 0.2], "object": "glass"}
    assert got["stitcher"] == {"voxel_size": 0.002}

    nodes.assert_alive()
    codes = nodes.stop(timeout=10.0)
    assert codes == {"camera_sim": 0, "stitcher": 0}
    assert not any(p.killed for p in nodes)
    err = nodes["camera_sim"].stderr_path.read_text()
    assert "--params-file" in err and f"ROS_DOMAIN_ID={ros_domain}" in err
    assert "stopping" in err


def test_stubborn_node_is_killed(start_nodes, fake_bin, rclpy_node, wait_for):
    nodes = start_nodes(
        ["stitcher"],
        bin_dir=fake_bin,
        params_file=fake_bin.parent / "vantage.yaml",
        env={"FAKE_NODE_MODE_stitcher": "stubborn"},
    )
    got = []
    rclpy_node.create_subscription(String, "/stitcher/params", got.append, vtl.QOS_LATCHED)
    # Past its SIGINT set-up once it has published.
    wait_for(lambda: got, timeout=30.0, desc="the stubborn node's params")
    codes = nodes.stop(timeout=1.0)
    assert nodes["stitcher"].killed and codes["stitcher"] == -9


def test_dead_node_is_reported(start_nodes, fake_bin, rclpy_node, rclpy_executor):
    nodes = start_nodes(
        ["camera_sim"],
        bin_dir=fake_bin,
        params_file=fake_bin.parent / "vantage.yaml",
        env={"FAKE_NODE_MODE_camera_sim": "crash"},
    )
    with pytest.raises(pytest.fail.Exception, match=r"node camera_sim exited with 3(.|\n)*crashing on purpose"):
        nodes.wait_in_graph(rclpy_executor, rclpy_node, timeout=20.0)
