"""Interop: /synthesize_grasp called from a real Jazzy rclpy client with clouds built in
Python, and /grasp_synthesizer's parameters through the standard rcl_interfaces
parameter services (what `ros2 service call` and `ros2 param` do)."""

from __future__ import annotations

import time

import numpy as np
import pytest
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
from sensor_msgs.msg import PointField
from vantage_msgs.srv import SynthesizeGrasp

import interop_helpers as ih
import vantage_testlib as vtl

# A 5 x 5 x 12 cm box standing on the table, off centre and yawed.
BOX = (0.05, 0.05, 0.12)
BOX_XY = (0.03, -0.02)
BOX_YAW = 0.4
OPENING = ih.OPENING
QUALITY = "grasp.quality_threshold"
BAD_REQUEST_DEADLINE = 2.5  # seconds: "a couple of seconds", not a hang


def _box_request(**kw) -> SynthesizeGrasp.Request:
    obj, table = vtl.box_on_table_points(BOX, BOX_XY, BOX_YAW, spacing=0.003, table_half_extent=0.2)
    req = SynthesizeGrasp.Request()
    req.use_latest = False
    req.object_points = vtl.xyz_to_cloud(obj)
    req.table_points = vtl.xyz_to_cloud(table)
    req.unexplored_points = vtl.empty_cloud()
    for k, v in kw.items():
        setattr(req, k, v)
    return req


@pytest.fixture
def synthesizer(start_nodes, rclpy_node, rclpy_executor):
    nodes = start_nodes(["grasp_synthesizer"])
    nodes.wait_in_graph(rclpy_executor, rclpy_node, timeout=30.0)
    client = rclpy_node.create_client(SynthesizeGrasp, "/synthesize_grasp")
    vtl.spin_until(rclpy_executor, client.service_is_ready, 15.0, desc="/synthesize_grasp server")
    # Warm-up call. rclpy's service_is_ready() turns true when the rclpy side has
    # matched the server, which can be before the Rust server's request reader has
    # matched rclpy's request writer: the first request is then dropped and re-sent on
    # Fast DDS's next heartbeat (3 s period; seen: the server logs it 3.0 s late). The
    # deadlines below are about the node's handling, so they start after this.
    t0 = time.monotonic()
    warm = vtl.call_service(rclpy_executor, client, SynthesizeGrasp.Request(use_latest=True), timeout=10.0)
    print(f"first /synthesize_grasp call answered after {time.monotonic() - t0:.2f} s: {warm.reason!r}")
    return nodes, client


def _get_params(node, executor, names):
    client = node.create_client(GetParameters, "/grasp_synthesizer/get_parameters")
    resp = vtl.call_service(executor, client, GetParameters.Request(names=list(names)), timeout=10.0)
    assert len(resp.values) == len(names), resp
    return [ih.from_param_value(v) for v in resp.values], resp.values


def test_synthesize_grasp_on_a_python_box(synthesizer, rclpy_node, rclpy_executor):
    nodes, client = synthesizer
    (threshold,), _ = _get_params(rclpy_node, rclpy_executor, [QUALITY])
    t0 = time.monotonic()
    resp = vtl.call_service(rclpy_executor, client, _box_request(), timeout=30.0)
    took = time.monotonic() - t0
    nodes.assert_alive()
    assert resp.success, f"no grasp on a 5x5x12 cm box: {resp.reason!r} (quality {resp.grasp.quality:.1f})"
    assert resp.reason == ""
    desc = ih.check_grasp_on_box(resp.grasp, BOX, BOX_XY, BOX_YAW, threshold)
    print(f"grasp in {took:.2f} s: {desc}")

    # The request's quality_threshold overrides the parameter for that call only.
    strict = vtl.call_service(rclpy_executor, client, _box_request(quality_threshold=179.5), timeout=30.0)
    if strict.success:  # only a near-perfect pair passes 179.5
        assert strict.grasp.quality >= 179.5
    else:
        assert "179.5" in strict.reason and strict.grasp.quality < 179.5, strict.reason


def _bad_clouds():
    good = vtl.xyz_to_cloud(vtl.box_on_table_points(BOX, BOX_XY, BOX_YAW, with_table=False)[0])
    n = good.width
    cases = {}
    cases["empty object cloud"] = (vtl.empty_cloud(), "empty")

    m = vtl.xyz_to_cloud(np.zeros((n, 3)))
    m.data = good.data
    m.point_step = 8  # x, y, z float32 need 12
    m.row_step = 8 * n
    cases["point_step smaller than the fields"] = (m, "object_points")

    m = vtl.xyz_to_cloud(np.zeros((n, 3)))
    m.data = good.data
    m.point_step = 20  # data no longer holds width * point_step bytes
    m.row_step = 20 * n
    cases["point_step larger than the data"] = (m, "object_points")

    m = vtl.xyz_to_cloud(np.zeros((n, 3)))
    m.data = good.data[: len(good.data) // 2]
    cases["data shorter than width*height*point_step"] = (m, "object_points")

    m = vtl.xyz_to_cloud(np.zeros((n, 3)))
    m.data = good.data
    m.fields = [f for f in m.fields if f.name != "x"]
    cases["no x field"] = (m, "object_points")

    m = vtl.xyz_to_cloud(np.zeros((n, 3)))
    m.data = good.data
    m.fields[2].datatype = PointField.UINT8
    cases["z of an unsupported datatype"] = (m, "object_points")

    m = vtl.xyz_to_cloud(np.zeros((n, 3)))
    m.data = good.data
    m.height, m.width = 7, 1000003  # width * height far beyond the data
    cases["width*height beyond the data"] = (m, "object_points")

    m = vtl.xyz_to_cloud(np.zeros((n, 3)))
    m.data = good.data
    m.header.frame_id = "camera_depth_optical_frame"
    cases["object cloud not in world"] = (m, "object_points")
    return cases


@pytest.mark.parametrize("case", list(_bad_clouds()))
def test_bad_synthesize_requests_fail_with_a_reason_quickly(case, synthesizer, rclpy_node, rclpy_executor):
    nodes, client = synthesizer
    cloud, must_mention = _bad_clouds()[case]
    req = _box_request(object_points=cloud)
    t0 = time.monotonic()
    future = client.call_async(req)
    vtl.spin_until(rclpy_executor, future.done, BAD_REQUEST_DEADLINE, desc=f"the reply to a bad request ({case})")
    took = time.monotonic() - t0
    resp = future.result()
    nodes.assert_alive()
    assert not resp.success, f"{case}: accepted ({resp.grasp})"
    assert resp.reason.strip(), f"{case}: failure without a reason"
    assert must_mention in resp.reason, f"{case}: reason {resp.reason!r} does not name {must_mention!r}"
    print(f"{case}: {took:.2f} s, reason {resp.reason!r}")

    # The server is still serving: a good request right after succeeds.
    ok = vtl.call_service(rclpy_executor, client, _box_request(), timeout=30.0)
    assert ok.success, f"after the bad request ({case}) a good one failed: {ok.reason!r}"


def test_use_latest_without_a_stitcher_fails_with_a_reason(synthesizer, rclpy_node, rclpy_executor):
    _, client = synthesizer
    resp = vtl.call_service(rclpy_executor, client, SynthesizeGrasp.Request(use_latest=True), timeout=BAD_REQUEST_DEADLINE)
    assert not resp.success and "no fused clouds" in resp.reason, resp.reason


def test_parameter_services_list_get_set_take_effect(synthesizer, rclpy_node, rclpy_executor):
    nodes, client = synthesizer
    base = "/grasp_synthesizer/"
    ex = rclpy_executor

    # list: every parameter of the node, dotted names (as `ros2 param list`).
    lister = rclpy_node.create_client(ListParameters, base + "list_parameters")
    listed = vtl.call_service(ex, lister, ListParameters.Request(), timeout=10.0).result
    names = set(listed.names)
    for want in (QUALITY, "grasp.opening", "world_frame", "max_points", "use_sim_time"):
        assert want in names, f"{want} not in list_parameters: {sorted(names)}"
    grasp_only = vtl.call_service(ex, lister, ListParameters.Request(prefixes=["grasp"], depth=0), timeout=10.0).result
    assert QUALITY in grasp_only.names and "world_frame" not in grasp_only.names, grasp_only

    # describe: the type of the threshold.
    describer = rclpy_node.create_client(DescribeParameters, base + "describe_parameters")
    desc = vtl.call_service(ex, describer, DescribeParameters.Request(names=[QUALITY]), timeout=10.0)
    assert [d.type for d in desc.descriptors] == [ParameterType.PARAMETER_DOUBLE], desc

    # get: values and types as the params file / defaults give them.
    (threshold, opening, frame), raw = _get_params(rclpy_node, ex, [QUALITY, "grasp.opening", "world_frame"])
    assert raw[0].type == ParameterType.PARAMETER_DOUBLE and 0.0 < threshold < 179.9, raw[0]
    assert abs(opening - OPENING) < 1e-6 and frame == "world", (opening, frame)

    before = vtl.call_service(ex, client, _box_request(), timeout=30.0)
    assert before.success, before.reason

    # bad sets are rejected, and change nothing.
    setter = rclpy_node.create_client(SetParameters, base + "set_parameters")
    bad = [
        ih.parameter(QUALITY, "high"),  # wrong type
        ih.parameter("grasp.no_such_parameter", 1.0),  # unknown name
    ]
    results = vtl.call_service(ex, setter, SetParameters.Request(parameters=bad), timeout=10.0).results
    assert len(results) == 2, results
    for p, r in zip(bad, results):
        assert not r.successful and r.reason.strip(), f"set {p.name}={ih.from_param_value(p.value)!r} accepted: {r}"
    (still,), _ = _get_params(rclpy_node, ex, [QUALITY])
    assert still == threshold

    # a good set of two parameters is accepted, read back, and changes the service's
    # behaviour: without contact refinement the box's best pair scores below 179.9
    # (refined, its opposite faces score exactly 180).
    good = [ih.parameter(QUALITY, 179.9), ih.parameter("grasp.refine_offset", 0.0)]
    results = vtl.call_service(ex, setter, SetParameters.Request(parameters=good), timeout=10.0).results
    assert [r.successful for r in results] == [True, True], results
    (now, offset), _ = _get_params(rclpy_node, ex, [QUALITY, "grasp.refine_offset"])
    assert abs(now - 179.9) < 1e-9 and offset == 0.0, (now, offset)
    after = vtl.call_service(ex, client, _box_request(), timeout=30.0)
    nodes.assert_alive()
    assert not after.success, (
        f"grasp.quality_threshold was set to 179.9 (and reads back as {now}), but /synthesize_grasp "
        f"still accepts a grasp of quality {after.grasp.quality:.2f} (the node does not apply "
        "parameter changes)"
    )
    assert "179.9" in after.reason and "threshold" in after.reason.lower(), after.reason
