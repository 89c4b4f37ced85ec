"""Interop: a "real camera driver" written with rclpy replaces /camera_sim.

The driver publishes an organized PointCloud2 in camera_depth_optical_frame (sensor
data QoS, point_step 16 with padding, NaN = no return) of a box on the table, ray cast
in numpy from known camera poses, plus the arm's TF: a static world -> driver_base on
/tf_static (transient local) and the moving driver_base -> camera_depth_optical_frame
on /tf at each cloud's stamp. The simulator is NOT started; the stitcher must fuse the
views into `world` and the grasp synthesizer must find a grasp on the box with
use_latest=true (the README's "Replacing the simulator with a real camera").
"""

from __future__ import annotations

import time

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import TransformStamped
from sensor_msgs.msg import PointCloud2
from tf2_msgs.msg import TFMessage
from vantage_msgs.srv import SynthesizeGrasp

import interop_helpers as ih
import vantage_testlib as vtl

BOX = (0.05, 0.05, 0.12)
BOX_XY = (0.04, -0.03)
BOX_YAW = 0.5
CENTRE = (BOX_XY[0], BOX_XY[1], BOX[2] / 2)
RADIUS = 0.40
# Two viewpoints (azimuth, polar) on the viewsphere, 100 degrees apart in azimuth.
VIEWS = [(0.3, np.radians(50.0)), (0.3 + np.radians(100.0), np.radians(45.0))]
BASE = np.eye(4)  # world <- driver_base: some fixed mount pose
BASE[:3, :3] = ih.quat_to_mat(0.0, 0.0, np.sin(0.35), np.cos(0.35))
BASE[:3, 3] = [0.3, -0.25, 0.02]
K = ih.Intrinsics()  # 320 x 240


def _now() -> Time:
    t = time.time_ns()
    return Time(sec=t // 10**9, nanosec=t % 10**9)


def _tf(parent: str, child: str, m: np.ndarray, stamp: Time) -> TransformStamped:
    t = TransformStamped()
    t.header.frame_id, t.header.stamp, t.child_frame_id = parent, stamp, child
    t.transform = ih.mat_to_transform(m)
    return t


def test_rclpy_driver_drives_stitcher_and_grasp_synthesizer(start_nodes, rclpy_node, rclpy_executor):
    nodes = ih.start_staggered(start_nodes, ["stitcher", "grasp_synthesizer"])
    n, ex = rclpy_node, rclpy_executor
    cloud_pub = n.create_publisher(PointCloud2, "/camera/depth/points", vtl.QOS_SENSOR)
    tf_pub = n.create_publisher(TFMessage, "/tf", vtl.QOS_DEFAULT)
    static_pub = n.create_publisher(TFMessage, "/tf_static", vtl.QOS_LATCHED)
    static_pub.publish(TFMessage(transforms=[_tf(ih.WORLD, "driver_base", BASE, _now())]))
    fused = {
        t: ih.Collector(n, PointCloud2, f"/stitcher/{t}_points", vtl.QOS_RELIABLE_LAST1)
        for t in ("object", "table", "unexplored")
    }
    ih.wait_matched_subscribers(ex, n, "/camera/depth/points", timeout=30.0)
    ih.wait_matched_subscribers(ex, n, "/tf", timeout=30.0)
    ih.wait_matched_publishers(ex, n, "/stitcher/object_points", timeout=30.0)
    nodes.assert_alive()

    for i, (az, polar) in enumerate(VIEWS):
        world_from_cam = ih.viewsphere_camera_pose(CENTRE, RADIUS, az, polar)
        cam_pts = ih.render_box_on_table(world_from_cam, BOX, BOX_XY, BOX_YAW, k=K)
        base_from_cam = np.linalg.inv(BASE) @ world_from_cam
        # Best effort: a cloud sent before the stitcher's reader matched is lost, so the
        # driver streams the view (new stamp and /tf each time, as a camera does) until
        # the stitcher's fused cloud of one of these stamps comes back.
        sent = set()

        def fused_this_view():
            nodes.assert_alive()
            last = fused["object"].last
            return last is not None and ih.stamp_key(last.header.stamp) in sent

        deadline = time.monotonic() + 20.0
        while not fused_this_view():
            assert time.monotonic() < deadline, (
                f"view {i}: no /stitcher/object_points for any of {len(sent)} clouds sent "
                f"(stitcher stderr: {nodes['stitcher'].stderr_tail(10)})"
            )
            stamp = _now()
            tf_pub.publish(TFMessage(transforms=[_tf("driver_base", ih.CAMERA_FRAME, base_from_cam, stamp)]))
            cloud_pub.publish(ih.organized_cloud(cam_pts, ih.CAMERA_FRAME, stamp))
            sent.add(ih.stamp_key(stamp))
            vtl.spin_until(ex, fused_this_view, 0.5, raise_on_timeout=False)
        print(f"view {i}: fused after {len(sent)} cloud(s)")

    # All three fused clouds of the last view, in world, where the box and table are.
    stamp = fused["object"].last.header.stamp
    vtl.spin_until(
        ex,
        lambda: all(c.last is not None and c.last.header.stamp == stamp for c in fused.values()),
        5.0,
        desc="table and unexplored clouds of the last view",
    )
    obj = vtl.cloud_to_xyz(fused["object"].last)
    table = vtl.cloud_to_xyz(fused["table"].last)
    for name, c in fused.items():
        assert c.last.header.frame_id == ih.WORLD, (name, c.last.header.frame_id)
    local = ih.world_box_footprint(obj, BOX_XY, BOX_YAW)
    margin = 0.01  # the 7.5 mm fusion voxel
    inside = (np.abs(local[:, 0]) <= BOX[0] / 2 + margin) & (np.abs(local[:, 1]) <= BOX[1] / 2 + margin)
    inside &= (local[:, 2] >= 0.0) & (local[:, 2] <= BOX[2] + margin)
    assert len(obj) >= 50 and inside.all(), (
        f"{len(obj)} object points, {(~inside).sum()} outside the box; e.g. {obj[~inside][:5]}"
    )
    # Both side faces seen from the two views, and the top.
    assert local[:, 2].max() > BOX[2] - margin and local[:, 2].min() < 0.03, (local[:, 2].min(), local[:, 2].max())
    assert len(table) > 100 and (np.abs(table[:, 2]) < 0.005).all(), (len(table), table[:, 2].min(), table[:, 2].max())
    near_box = np.linalg.norm(ih.world_box_footprint(table, BOX_XY, BOX_YAW)[:, :2], axis=1) < 0.02
    assert not near_box.any(), "no table points under the box"

    client = n.create_client(SynthesizeGrasp, "/synthesize_grasp")
    resp = vtl.call_service(ex, client, SynthesizeGrasp.Request(use_latest=True), timeout=30.0)
    # The fused topics are volatile: if the grasp synthesizer's reader matched the
    # stitcher only after the last view was fused (endpoint discovery between the two
    # Rust nodes can lag), it has nothing yet. The driver then streams the last view
    # again, as a camera would, and the stitcher re-publishes the (identical) fusion.
    deadline = time.monotonic() + 20.0
    while not resp.success and resp.reason == "no fused clouds received yet":
        assert time.monotonic() < deadline, "the grasp synthesizer never received the stitcher's clouds"
        stamp = _now()
        tf_pub.publish(TFMessage(transforms=[_tf("driver_base", ih.CAMERA_FRAME, base_from_cam, stamp)]))
        cloud_pub.publish(ih.organized_cloud(cam_pts, ih.CAMERA_FRAME, stamp))
        vtl.spin_until(ex, lambda: False, 0.5, raise_on_timeout=False)
        resp = vtl.call_service(ex, client, SynthesizeGrasp.Request(use_latest=True), timeout=30.0)
    nodes.assert_alive()
    assert resp.success, f"no grasp from the driver's views: {resp.reason!r} (quality {resp.grasp.quality:.1f})"
    desc = ih.check_grasp_on_box(resp.grasp, BOX, BOX_XY, BOX_YAW, threshold=150.0, tol=0.006)
    print(desc)
