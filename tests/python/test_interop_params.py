"""Interop: every node's parameter services answer a real Jazzy rclpy client (the raw
rcl_interfaces services `ros2 param` calls) as an rclcpp node's do: a set that fails
validation is refused with the reason and stores nothing, set_parameters_atomically is
all or nothing, read-only parameters refuse sets, describe_parameters gives the
description of params/vantage.yaml, the type and the ranges, and /parameter_events
carries every accepted change and nothing else."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Dict, List, Sequence, Tuple

import pytest
from rcl_interfaces.msg import ParameterEvent
from rcl_interfaces.srv import (
    DescribeParameters,
    GetParameters,
    ListParameters,
    SetParameters,
    SetParametersAtomically,
)
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

import interop_helpers as ih
import vantage_testlib as vtl

PARAMS_FILE = vtl.REPO / "params" / "vantage.yaml"
NAN = float("nan")
# The f32 nearest pi/2 (the stitcher's tilt limit, an f32 parameter), as a double.
F32_HALF_PI = 1.5707963705062866
EVENT_TIMEOUT = 10.0


@dataclass
class Case:
    """What one node's parameter services must do."""

    # A rejected set per entry: (name, value); each must leave the old value.
    rejected: List[Tuple[str, object]]
    # An accepted set and the value to restore afterwards.
    accepted: Tuple[str, object, object]
    # set_parameters_atomically: all good (accepted together) and one bad (refused:
    # nothing of it is stored).
    atomic_good: List[Tuple[str, object]]
    atomic_bad: List[Tuple[str, object]]
    # Parameters fixed at start-up (besides use_sim_time), with a value to try.
    read_only: Dict[str, object]
    # Closed floating-point ranges and integer minimums describe_parameters must give
    # (every other parameter has none).
    float_ranges: Dict[str, Tuple[float, float]] = field(default_factory=dict)
    int_min: Dict[str, int] = field(default_factory=dict)


CASES = {
    "camera_sim": Case(
        rejected=[
            ("scene.standing_probability", 1.5),
            ("scene.standing_probability", -0.1),
            ("scene.standing_probability", NAN),
            ("scene.standing_probability", "often"),
            ("scene.radius", 0.0),
            ("scene.max_polar_deg", 95.0),
            ("camera.noise_std", -0.001),
            ("noise.lateral_px", -1.0),
            ("noise.dropout_end_deg", 95.0),
            ("noise.dropout_start_deg", 85.0),  # above dropout_end_deg (80)
            ("no_such_parameter", 1.0),
        ],
        accepted=("scene.standing_probability", 0.25, 0.5),
        atomic_good=[("scene.xy_range", 0.02), ("grasp.opening", 0.07)],
        atomic_bad=[("scene.xy_range", 0.03), ("scene.radius", -0.4)],
        read_only={
            "urdf": "/tmp/other.urdf",
            "seed": 4,
            "world_frame": "map",
            "publish_rate_hz": 5.0,
            "camera.intrinsics.width": 320,
            "camera.intrinsics.height": 240,
            "camera_model": "d435_depth",
            "execute_steps": False,
            "follow_joint_trajectory_action": "/other/follow_joint_trajectory",
            "controller_rate_hz": 10.0,
        },
        float_ranges={
            "controller_rate_hz": (1.0, 1000.0),
            "scene.standing_probability": (0.0, 1.0),
            "noise.dropout_start_deg": (0.0, 90.0),
            "noise.dropout_end_deg": (0.0, 90.0),
        },
    ),
    "stitcher": Case(
        rejected=[
            ("stitch.voxel", 0.0),
            ("stitch.voxel", -0.0075),
            ("stitch.voxel", NAN),
            ("stitch.voxel", "fine"),
            ("stitch.voxel", 1),  # an integer for a double, as rclcpp refuses it
            ("stitch.table.max_tilt", 2.0),
            ("tf_wait_s", -1.0),
            ("tf_cache_s", 0.0),
            ("tf_cache_s", 601.0),
            ("max_points", 0),
            ("stitch.table.ransac.probability", 1.0),
            ("camera_frame", "/"),
        ],
        accepted=("stitch.voxel", 0.01, 0.0075),
        atomic_good=[("tf_wait_s", 0.25), ("stitch.table.margin", 0.004)],
        atomic_bad=[("tf_wait_s", 0.75), ("stitch.table.ransac.iterations", 0)],
        read_only={},
        float_ranges={"stitch.table.max_tilt": (0.0, F32_HALF_PI)},
        int_min={
            "max_points": 1,
            "max_pending_clouds": 1,
            "max_pending_bytes": 1,
            "stitch.table.ransac.iterations": 1,
        },
    ),
    "grasp_synthesizer": Case(
        # The cases first: 999, -5 and a zero voxel were reported as set.
        rejected=[
            ("grasp.quality_threshold", 999.0),
            ("grasp.quality_threshold", -5.0),
            ("grasp.voxel", 0.0),
            ("grasp.quality_threshold", NAN),
            ("grasp.quality_threshold", "high"),
            ("grasp.normal_k", 2),
            ("grasp.normal_k", 10.0),
            # Rule across parameters: no width fits (min_width >= opening - 2 * clearance).
            ("grasp.min_width", 0.07),
        ],
        accepted=("grasp.quality_threshold", 160.0, 150.0),
        # min_width 0.07 is refused alone (above); with a wider opening, in one
        # atomic set, the combined parameters are valid.
        atomic_good=[("grasp.min_width", 0.07), ("grasp.opening", 0.1)],
        atomic_bad=[("grasp.opening", 0.12), ("grasp.refine_margin", 200.0)],
        read_only={},
        float_ranges={
            "grasp.max_curvature": (0.0, 1.0),
            "grasp.quality_threshold": (0.0, 180.0),
            "grasp.refine_margin": (0.0, 180.0),
        },
        int_min={
            "max_points": 1,
            "grasp.normal_k": 3,
            "grasp.min_patch_neighbours": 2,
            "grasp.approach_samples": 1,
            "grasp.max_candidates": 1,
        },
    ),
    "viewpoint_policy": Case(
        rejected=[
            ("episode.step_deg", 180.0),
            ("episode.step_deg", 0.0),
            ("episode.step_deg", NAN),
            ("episode.step_deg", "wide"),
            ("episode.max_steps", -1),
            ("observe_timeout_s", 0.0),
            ("policy", "no_such_policy"),
        ],
        accepted=("policy", "random", "heuristic"),
        atomic_good=[("episode.step_deg", 30.0), ("episode.max_steps", 3)],
        atomic_bad=[("episode.step_deg", 25.0), ("scene.max_polar_deg", 91.0)],
        read_only={"urdf": "/tmp/other.urdf"},
    ),
    "arm_commander": Case(
        rejected=[
            ("timeout_slack", 0.5),
            ("timeout_slack", NAN),
            ("timeout_slack", "long"),
            ("server_timeout_s", 0.0),
            ("max_polar_deg", 95.0),
            ("motion.max_velocity", -1.0),
            ("motion.waypoint_deg", 0.0),
            ("motion.max_joint_jump", 8.0),
            ("no_such_parameter", 1.0),
        ],
        accepted=("motion.max_velocity", 0.25, 0.5),
        atomic_good=[("timeout_slack", 3.0), ("motion.waypoint_deg", 1.0)],
        atomic_bad=[("timeout_slack", 4.0), ("motion.max_acceleration", 0.0)],
        read_only={
            "urdf": "/tmp/other.urdf",
            "world_frame": "map",
            "follow_joint_trajectory_action": "/other/follow_joint_trajectory",
        },
        float_ranges={"timeout_slack": (1.0, 100.0)},
    ),
}


def yaml_descriptions(node: str) -> Dict[str, str]:
    """The comment after each key of ``node``'s section of params/vantage.yaml (or of a
    commented-out key), by dotted name: what the file says each parameter is."""
    out: Dict[str, str] = {}
    stack: List[Tuple[int, str]] = []
    key_re = re.compile(r"^(\s*)(#\s*)?([A-Za-z0-9_]+):(.*)$")
    for line in PARAMS_FILE.read_text().splitlines():
        m = key_re.match(line)
        if not m:
            continue
        indent, commented, key, rest = len(m.group(1)), bool(m.group(2)), m.group(3), m.group(4)
        while stack and stack[-1][0] >= indent:
            stack.pop()
        path = [k for _, k in stack]
        if commented:
            desc = rest.strip()
        else:
            value, _, comment = rest.partition(" #")
            desc = comment.strip() if value.strip() else ""
        if path[:2] == [node, "ros__parameters"] and desc:
            out[".".join(path[2:] + [key])] = desc
        if not commented:
            stack.append((indent, key))
    return out


class Params:
    """The raw rcl_interfaces clients of one node, and its /parameter_events."""

    def __init__(self, node, executor, name: str):
        self.ex, self.name = executor, name
        base = f"/{name}/"
        self.lister = node.create_client(ListParameters, base + "list_parameters")
        self.getter = node.create_client(GetParameters, base + "get_parameters")
        self.setter = node.create_client(SetParameters, base + "set_parameters")
        self.atomic = node.create_client(SetParametersAtomically, base + "set_parameters_atomically")
        self.describer = node.create_client(DescribeParameters, base + "describe_parameters")
        # Transient local: the node's event writer keeps its last event, so the first
        # accepted set's event arrives even if it was sent before this reader matched.
        qos = QoSProfile(
            depth=1000,
            history=HistoryPolicy.KEEP_LAST,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self.events: List[ParameterEvent] = []
        node.create_subscription(
            ParameterEvent,
            "/parameter_events",
            lambda m: self.events.append(m) if m.node == f"/{name}" else None,
            qos,
        )

    def call(self, client, request):
        return vtl.call_service(self.ex, client, request, timeout=10.0)

    def names(self) -> List[str]:
        return list(self.call(self.lister, ListParameters.Request()).result.names)

    def get(self, *names: str):
        values = self.call(self.getter, GetParameters.Request(names=list(names))).values
        assert len(values) == len(names), (names, values)
        return [ih.from_param_value(v) for v in values]

    def set(self, pairs: Sequence[Tuple[str, object]]):
        req = SetParameters.Request(parameters=[ih.parameter(n, v) for n, v in pairs])
        results = self.call(self.setter, req).results
        assert len(results) == len(pairs), results
        return results

    def set_atomically(self, pairs: Sequence[Tuple[str, object]]):
        req = SetParametersAtomically.Request(parameters=[ih.parameter(n, v) for n, v in pairs])
        return self.call(self.atomic, req).result

    def wait_event(self, count: int) -> List[ParameterEvent]:
        vtl.spin_until(
            self.ex, lambda: len(self.events) >= count, EVENT_TIMEOUT, desc=f"{count} /parameter_events of /{self.name}"
        )
        return self.events


def _changed(event: ParameterEvent) -> Dict[str, object]:
    assert not event.new_parameters and not event.deleted_parameters, event
    return {p.name: ih.from_param_value(p.value) for p in event.changed_parameters}


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-12)
    return a == b


@pytest.fixture(params=list(CASES))
def node_params(request, start_nodes, rclpy_node, rclpy_executor):
    name = request.param
    nodes = start_nodes([name])
    nodes.wait_in_graph(rclpy_executor, rclpy_node, timeout=30.0)
    return nodes, Params(rclpy_node, rclpy_executor, name), CASES[name]


def test_rejected_sets_keep_the_old_value_and_accepted_ones_are_published(node_params):
    nodes, p, case = node_params
    key, value, restore = case.accepted

    # An accepted set: read back, and on /parameter_events (this also shows the
    # events reader is matched before the rejected sets below).
    (before,) = p.get(key)
    assert _same(before, restore), (key, before)
    [r] = p.set([(key, value)])
    assert r.successful, f"{p.name}: set {key}={value!r} refused: {r.reason}"
    assert _same(p.get(key)[0], value)
    changed = _changed(p.wait_event(1)[-1])
    assert list(changed) == [key] and _same(changed[key], value), changed
    seen = len(p.events)

    # Every rejected set: successful false with a reason naming the parameter, and a
    # get then returns the old value.
    for name, bad in case.rejected:
        old = p.get(name) if name in p.names() else None
        [r] = p.set([(name, bad)])
        assert not r.successful, f"{p.name}: set {name}={bad!r} was accepted"
        assert name in r.reason, f"{p.name}: set {name}={bad!r}: reason {r.reason!r} does not name it"
        if old is not None:
            now = p.get(name)
            assert all(_same(a, b) for a, b in zip(now, old)), f"{p.name}: {name} is {now} after a refused set, was {old}"

    # Restoring is accepted, and it is the only event since: the refused sets sent none
    # (one writer delivers in order, so an event of theirs would have come first).
    [r] = p.set([(key, restore)])
    assert r.successful, r.reason
    events = p.wait_event(seen + 1)[seen:]
    assert len(events) == 1, f"{p.name}: events after refused sets: {[_changed(e) for e in events]}"
    assert list(_changed(events[0])) == [key] and _same(_changed(events[0])[key], restore)
    nodes.assert_alive()


def test_set_parameters_atomically_is_all_or_nothing(node_params):
    nodes, p, case = node_params
    names = [n for n, _ in case.atomic_good + case.atomic_bad]
    before = dict(zip(names, p.get(*names)))

    r = p.set_atomically(case.atomic_bad)
    assert not r.successful and r.reason, f"{p.name}: atomic {case.atomic_bad} accepted"
    after = dict(zip(names, p.get(*names)))
    assert all(_same(after[n], before[n]) for n in names), f"{p.name}: a refused atomic set changed {before} -> {after}"

    seen = len(p.events)
    r = p.set_atomically(case.atomic_good)
    assert r.successful, f"{p.name}: atomic {case.atomic_good} refused: {r.reason}"
    for n, v in case.atomic_good:
        assert _same(p.get(n)[0], v), (n, p.get(n))
    # One event with every parameter of the set (rclcpp publishes one per atomic set).
    events = p.wait_event(seen + 1)[seen:]
    assert len(events) == 1, [_changed(e) for e in events]
    changed = _changed(events[0])
    assert sorted(changed) == sorted(n for n, _ in case.atomic_good), changed
    assert all(_same(changed[n], v) for n, v in case.atomic_good), changed
    nodes.assert_alive()


def test_read_only_parameters_refuse_a_set(node_params):
    nodes, p, case = node_params
    for name, value in {"use_sim_time": True, **case.read_only}.items():
        (old,) = p.get(name)
        [r] = p.set([(name, value)])
        assert not r.successful and r.reason == f"Trying to set a read-only parameter: {name}.", (name, r)
        r = p.set_atomically([(name, value)])
        assert not r.successful and r.reason == f"Trying to set a read-only parameter: {name}.", (name, r)
        assert _same(p.get(name)[0], old), name
    nodes.assert_alive()


def test_describe_gives_the_params_file_description_type_and_ranges(node_params):
    nodes, p, case = node_params
    names = p.names()
    want = yaml_descriptions(p.name)
    assert want, f"no descriptions for {p.name} in {PARAMS_FILE}"
    resp = p.call(p.describer, DescribeParameters.Request(names=names))
    types = p.call(p.getter, GetParameters.Request(names=names)).values
    assert [d.name for d in resp.descriptors] == names, resp
    read_only = {"use_sim_time", *case.read_only}
    for d, v in zip(resp.descriptors, types):
        if d.name != "use_sim_time":
            assert d.description == want.get(d.name), f"{p.name} {d.name}: {d.description!r}, file says {want.get(d.name)!r}"
        assert d.type == v.type, (d.name, d.type, v.type)
        assert d.read_only == (d.name in read_only), (d.name, d.read_only)
        fr = [(r.from_value, r.to_value) for r in d.floating_point_range]
        assert fr == ([case.float_ranges[d.name]] if d.name in case.float_ranges else []), (d.name, fr)
        ir = [(r.from_value, r.to_value) for r in d.integer_range]
        assert ir == ([(case.int_min[d.name], 2**63 - 1)] if d.name in case.int_min else []), (d.name, ir)
    # An undeclared name: rclcpp answers with no descriptors at all.
    resp = p.call(p.describer, DescribeParameters.Request(names=[names[0], "no_such_parameter"]))
    assert list(resp.descriptors) == [], resp
    nodes.assert_alive()
