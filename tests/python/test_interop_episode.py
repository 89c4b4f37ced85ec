"""Interop: a whole viewpoint-optimization episode over DDS, started from rclpy with
/viewpoint_policy/start_episode (what `ros2 service call` does) and its /grasp_result
received in rclpy with reliable + transient-local QoS (what `ros2 topic echo
/grasp_result` does), including by a subscriber that joins after the episode ended."""

from __future__ import annotations

import time

import rclpy
from vantage_msgs.msg import GraspResult, ViewsphereStep
from vantage_msgs.srv import StartEpisode

import interop_helpers as ih
import vantage_testlib as vtl

OBJECT, SEED, POLICY = "square_prism", 2, "heuristic"
EPISODE_TIMEOUT = 90.0  # 6 views at most (max_steps 5): render, fuse, synthesize each


def _check_result(r: GraspResult, t_start: float) -> None:
    desc = (
        f"success {r.success} reason {r.reason!r} steps {r.steps} directions {list(r.directions)} "
        f"qualities {[round(q, 1) for q in r.qualities]} policy {r.policy!r} object {r.object!r} seed {r.seed}"
    )
    assert (r.object, r.seed, r.policy) == (OBJECT, SEED, POLICY), desc
    assert r.header.frame_id == "world", desc
    stamp = r.header.stamp.sec + r.header.stamp.nanosec * 1e-9
    assert t_start - 1.0 <= stamp <= time.time() + 1.0, f"stamp {stamp} not during the episode: {desc}"
    assert 0 <= r.steps <= 5, desc
    assert len(r.directions) == r.steps, desc
    assert all(d <= ViewsphereStep.NE for d in r.directions), desc
    assert len(r.qualities) == r.steps + 1, desc
    assert all(0.0 <= q <= 180.0 for q in r.qualities), desc
    if r.success:
        assert r.reason == "", desc
        assert r.grasp.quality >= 150.0 - 1e-6 and abs(r.grasp.quality - r.qualities[-1]) < 1e-3, desc
        assert 0.0 < r.grasp.width <= 0.08, desc
        assert r.grasp.pose.header.frame_id == "world", desc
    else:
        assert r.reason.strip(), desc


def test_episode_result_reaches_rclpy_and_is_latched(start_nodes, rclpy_context, rclpy_node, rclpy_executor):
    nodes = ih.start_staggered(start_nodes, ih.NODES)
    results = ih.Collector(rclpy_node, GraspResult, "/grasp_result", vtl.QOS_LATCHED)
    client = rclpy_node.create_client(StartEpisode, "/viewpoint_policy/start_episode")
    vtl.spin_until(rclpy_executor, client.service_is_ready, 30.0, desc="/viewpoint_policy/start_episode")
    ih.wait_matched_publishers(rclpy_executor, rclpy_node, "/grasp_result", timeout=30.0)
    nodes.assert_alive()
    assert len(results) == 0, "no episode has run: nothing latched yet"

    t_start = time.time()
    reply = vtl.call_service(
        rclpy_executor, client, StartEpisode.Request(object=OBJECT, seed=SEED, policy=POLICY), timeout=30.0
    )
    assert reply.accepted, f"start_episode refused: {reply.reason!r}"
    # A second start while the episode runs is refused with a reason.
    busy = vtl.call_service(rclpy_executor, client, StartEpisode.Request(object=OBJECT, seed=SEED), timeout=10.0)
    if len(results) == 0:
        assert not busy.accepted and "running" in busy.reason, busy

    def done():
        nodes.assert_alive()
        return len(results) > 0

    vtl.spin_until(rclpy_executor, done, EPISODE_TIMEOUT, desc="/grasp_result of the episode")
    took = time.time() - t_start
    r = results.msgs[0]
    _check_result(r, t_start)
    print(f"episode took {took:.1f} s: success {r.success}, steps {r.steps}, qualities {list(r.qualities)}")

    # A late `ros2 topic echo /grasp_result`: a new node (its own participant) that
    # subscribes after the episode ended still gets the result.
    late_ctx = rclpy.context.Context()
    rclpy.init(context=late_ctx, domain_id=rclpy_context.get_domain_id())
    try:
        late = rclpy.create_node("late_echo", context=late_ctx)
        ex = rclpy.executors.SingleThreadedExecutor(context=late_ctx)
        ex.add_node(late)
        late_results = ih.Collector(late, GraspResult, "/grasp_result", vtl.QOS_LATCHED)
        vtl.spin_until(ex, lambda: len(late_results) > 0, 20.0, desc="the latched /grasp_result (late subscriber)")
        lr = late_results.msgs[0]
        assert (lr.header.stamp, lr.seed, lr.steps, list(lr.qualities)) == (
            r.header.stamp,
            r.seed,
            r.steps,
            list(r.qualities),
        ), (lr, r)
        # And a late subscription in the first node too.
        again = ih.Collector(rclpy_node, GraspResult, "/grasp_result", vtl.QOS_LATCHED)
        vtl.spin_until(rclpy_executor, lambda: len(again) > 0, 20.0, desc="the latched /grasp_result (2nd sub)")
        assert again.msgs[0].header.stamp == r.header.stamp
        ex.shutdown(timeout_sec=2.0)
        late.destroy_node()
    finally:
        late_ctx.try_shutdown()
    nodes.assert_alive()
