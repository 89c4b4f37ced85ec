"""Self-check of the ROS 2 Jazzy test peer, independent of the Rust nodes.

Proves that the venv (rclpy + Fast DDS) and the generated vantage_msgs / test-only
tf2_msgs types work: pub/sub and service round trips on a unique domain, and
PointCloud2 clouds built with numpy, checked with rclpy's and rosbags' CDR code.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rclpy.serialization import deserialize_message, serialize_message

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, TransformStamped, Vector3
from sensor_msgs.msg import PointCloud2, PointField
from tf2_msgs.msg import TFMessage
from vantage_msgs.msg import Grasp, GraspResult, ViewsphereStep
from vantage_msgs.srv import SynthesizeGrasp

import vantage_testlib as vtl

INSTALL = Path(__import__("os").environ.get("VANTAGE_ROS_INSTALL", vtl.REPO / ".venv-ros" / "vantage_install"))


def _grasp() -> Grasp:
    g = Grasp()
    g.pose.header.frame_id = "world"
    g.pose.header.stamp = Time(sec=12, nanosec=345)
    g.pose.pose.position = Point(x=0.01, y=-0.02, z=0.06)
    g.pose.pose.orientation.x = 0.0
    g.pose.pose.orientation.y = 0.7071067811865476
    g.pose.pose.orientation.z = 0.0
    g.pose.pose.orientation.w = 0.7071067811865476
    g.contact_a = Point(x=0.01, y=-0.05, z=0.06)
    g.contact_b = Point(x=0.01, y=0.01, z=0.06)
    g.normal_a = Vector3(x=0.0, y=-1.0, z=0.0)
    g.normal_b = Vector3(x=0.0, y=1.0, z=0.0)
    g.approach = Vector3(x=1.0, y=0.0, z=0.0)
    g.width = 0.06
    g.quality = 179.5
    return g


def _grasp_result() -> GraspResult:
    r = GraspResult()
    r.header.frame_id = "world"
    r.header.stamp = Time(sec=100, nanosec=7)
    r.success = True
    r.reason = ""
    r.grasp = _grasp()
    r.steps = 3
    r.policy = "heuristic"
    r.object = "square_prism"
    r.seed = 2**40 + 3
    r.directions = [ViewsphereStep.N, ViewsphereStep.SE, ViewsphereStep.NE]
    r.qualities = [120.0, 150.5, 170.25, 179.5]
    return r


def test_grasp_result_pubsub_transient_local(rclpy_node, wait_for):
    """GraspResult (nested Grasp, arrays, uint64) over reliable transient-local
    QoS, as /grasp_result in the contract: a subscriber that joins after the
    publish still gets the message."""
    sent = _grasp_result()
    pub = rclpy_node.create_publisher(GraspResult, "/grasp_result", vtl.QOS_LATCHED)
    pub.publish(sent)

    got = []
    rclpy_node.create_subscription(GraspResult, "/grasp_result", got.append, vtl.QOS_LATCHED)
    wait_for(lambda: got, timeout=10.0, desc="the latched GraspResult")
    msg = got[0]
    assert msg == sent
    assert msg.grasp.pose.pose.orientation.y == pytest.approx(0.7071067811865476)
    assert list(msg.directions) == [0, 5, 7]
    assert msg.seed == 2**40 + 3


def test_tf_message_pubsub(rclpy_node, wait_for):
    """tf2_msgs/TFMessage (the test-only package) on /tf."""
    msg = TFMessage()
    for i, (parent, child) in enumerate([("world", "base_link"), ("base_link", "camera_link")]):
        t = TransformStamped()
        t.header.frame_id = parent
        t.header.stamp = Time(sec=5, nanosec=i)
        t.child_frame_id = child
        t.transform.translation = Vector3(x=0.1 * i, y=-0.2, z=0.3)
        t.transform.rotation.z = 0.3826834323650898
        t.transform.rotation.w = 0.9238795325112867
        msg.transforms.append(t)

    got = []
    pub = rclpy_node.create_publisher(TFMessage, "/tf", vtl.QOS_DEFAULT)
    rclpy_node.create_subscription(TFMessage, "/tf", got.append, vtl.QOS_DEFAULT)
    wait_for(lambda: pub.get_subscription_count() > 0, timeout=10.0, desc="/tf match")
    pub.publish(msg)
    wait_for(lambda: got, timeout=10.0, desc="a TFMessage on /tf")
    assert got[0] == msg
    assert [t.child_frame_id for t in got[0].transforms] == ["base_link", "camera_link"]


def test_synthesize_grasp_service(rclpy_context, rclpy_executor, rclpy_node):
    """vantage_msgs/srv/SynthesizeGrasp between an rclpy server node and client."""
    server_node = rclpy.create_node("fake_grasp_synthesizer", context=rclpy_context)
    rclpy_executor.add_node(server_node)
    seen = {}

    def handle(req, resp):
        pts = vtl.cloud_to_xyz(req.object_points)
        seen["n"] = len(pts)
        seen["threshold"] = req.quality_threshold
        resp.success = len(pts) > 0
        resp.reason = "" if resp.success else "empty object cloud"
        resp.grasp = _grasp()
        resp.grasp.width = float(np.ptp(pts[:, 1])) if len(pts) else 0.0
        return resp

    try:
        server_node.create_service(SynthesizeGrasp, "/synthesize_grasp", handle)
        client = rclpy_node.create_client(SynthesizeGrasp, "/synthesize_grasp")

        req = SynthesizeGrasp.Request()
        req.use_latest = False
        req.object_points = vtl.make_box_on_table_cloud(size=(0.05, 0.07, 0.1), with_table=False)
        req.table_points = vtl.empty_cloud()
        req.unexplored_points = vtl.empty_cloud()
        req.quality_threshold = 160.0
        resp = vtl.call_service(rclpy_executor, client, req, timeout=10.0)

        assert resp.success, resp.reason
        assert seen["n"] == req.object_points.width > 100
        assert seen["threshold"] == 160.0
        assert resp.grasp.width == pytest.approx(0.07, abs=1e-6)
        assert resp.grasp.pose.header.frame_id == "world"

        empty = SynthesizeGrasp.Request()
        empty.object_points = vtl.empty_cloud()
        resp = vtl.call_service(rclpy_executor, client, empty, timeout=10.0)
        assert not resp.success and resp.reason == "empty object cloud"
    finally:
        rclpy_executor.remove_node(server_node)
        server_node.destroy_node()


@pytest.mark.parametrize("point_step", [16, 12])
def test_pointcloud2_roundtrip(rclpy_node, wait_for, point_step):
    """A numpy-built box-on-table cloud crosses DDS intact: decoded by rclpy and,
    from the raw CDR bytes, by rosbags' independent deserializer."""
    from rosbags.typesys import Stores, get_typestore

    cloud = vtl.make_box_on_table_cloud(size=(0.06, 0.04, 0.12), point_step=point_step)
    want = vtl.cloud_to_xyz(cloud)
    assert cloud.width == len(want) > 1000

    got, raw = [], []
    topic = "/stitcher/object_points"
    pub = rclpy_node.create_publisher(PointCloud2, topic, vtl.QOS_RELIABLE_LAST1)
    rclpy_node.create_subscription(PointCloud2, topic, got.append, vtl.QOS_RELIABLE_LAST1)
    rclpy_node.create_subscription(PointCloud2, topic, raw.append, vtl.QOS_RELIABLE_LAST1, raw=True)
    wait_for(lambda: pub.get_subscription_count() >= 2, timeout=10.0, desc=f"{topic} matches")
    pub.publish(cloud)
    wait_for(lambda: got and raw, timeout=10.0, desc=f"the cloud on {topic} (typed and raw)")

    msg = got[0]
    assert msg.header.frame_id == "world"
    assert (msg.height, msg.width, msg.point_step) == (1, cloud.width, point_step)
    assert msg.row_step == point_step * cloud.width
    assert [(f.name, f.offset, f.datatype, f.count) for f in msg.fields] == [
        ("x", 0, PointField.FLOAT32, 1),
        ("y", 4, PointField.FLOAT32, 1),
        ("z", 8, PointField.FLOAT32, 1),
    ]
    np.testing.assert_array_equal(vtl.cloud_to_xyz(msg), want)

    data = bytes(raw[0])
    assert data[:2] == b"\x00\x01"  # CDR little-endian encapsulation
    # Not compared byte for byte with serialize_message(cloud): CDR alignment
    # padding is unspecified and Fast DDS does not zero it.
    assert len(data) == len(serialize_message(cloud))
    assert deserialize_message(data, PointCloud2) == msg
    ts = get_typestore(Stores.ROS2_JAZZY)
    rb = ts.deserialize_cdr(data, "sensor_msgs/msg/PointCloud2")
    assert rb.header.frame_id == "world" and rb.width == cloud.width
    assert rb.point_step == point_step
    assert bytes(rb.data) == bytes(cloud.data)


def test_make_box_on_table_cloud_geometry():
    size = (0.06, 0.04, 0.12)
    obj, table = vtl.box_on_table_points(size=size, centre_xy=(0.1, -0.05))
    cloud = vtl.make_box_on_table_cloud(size=size, centre_xy=(0.1, -0.05))
    xyz = vtl.cloud_to_xyz(cloud)
    assert cloud.header.frame_id == "world" and cloud.height == 1 and cloud.is_dense
    assert cloud.point_step == 16 and cloud.width == len(obj) + len(table)
    np.testing.assert_allclose(xyz[: len(obj)], obj, atol=1e-6)
    # Object inside its box, resting on the table; the top face is at z = size[2].
    assert np.all(np.abs(obj[:, 0] - 0.1) <= size[0] / 2 + 1e-6)
    assert np.all(np.abs(obj[:, 1] + 0.05) <= size[1] / 2 + 1e-6)
    assert obj[:, 2].min() == pytest.approx(0.0, abs=1e-9)
    assert obj[:, 2].max() == pytest.approx(size[2])
    # Table: the plane z = 0 with the footprint cut out.
    assert np.all(table[:, 2] == 0.0)
    inside = (np.abs(table[:, 0] - 0.1) < size[0] / 2) & (np.abs(table[:, 1] + 0.05) < size[1] / 2)
    assert not inside.any()
    # 12-byte layout and no table.
    c12 = vtl.make_box_on_table_cloud(size=size, point_step=12, with_table=False)
    assert c12.point_step == 12 and len(c12.data) == 12 * c12.width
    assert c12.width == len(obj)


def test_type_hashes_match_rosbags():
    """The RIHS01 type hashes of the generated types equal the ones rosbags
    computes from the definitions: tf2_msgs/TFMessage equals upstream Jazzy's
    (the test-only package is a faithful stand-in), and vantage_msgs' agree
    with an independent implementation."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    def generated_hash(pkg: str, kind: str, name: str) -> str:
        d = json.loads((INSTALL / "share" / pkg / kind / f"{name}.json").read_text())
        want = f"{pkg}/{kind}/{name}"
        return next(h["hash_string"] for h in d["type_hashes"] if h["type_name"] == want)

    ts = get_typestore(Stores.ROS2_JAZZY)
    assert generated_hash("tf2_msgs", "msg", "TFMessage") == ts.hash_rihs01("tf2_msgs/msg/TFMessage")

    msg_dir = vtl.REPO / "msg_defs" / "vantage_msgs" / "msg"
    types = {}
    for f in sorted(msg_dir.glob("*.msg")):
        types.update(get_types_from_msg(f.read_text(), f"vantage_msgs/msg/{f.stem}"))
    ts.register(types)
    for f in sorted(msg_dir.glob("*.msg")):
        assert generated_hash("vantage_msgs", "msg", f.stem) == ts.hash_rihs01(
            f"vantage_msgs/msg/{f.stem}"
        ), f.stem


def test_graph_sees_own_node(rclpy_node, wait_for, ros_domain):
    """The graph API works on the unique domain (used to wait for Rust nodes)."""
    assert rclpy_node.context.get_domain_id() == ros_domain
    wait_for(lambda: vtl.names_in_graph(rclpy_node, [rclpy_node.get_name()]), timeout=5.0,
             desc="own node in the graph")
