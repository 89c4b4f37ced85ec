"""Helpers of the interop tests (test_interop_*.py) against the running Rust nodes.

Rigid-transform math (numpy 4x4 matrices), a /tf + /tf_static listener that composes
the tree, the viewsphere camera pose of docs/ARCHITECTURE.md, a numpy ray caster of a
box standing on the table (the "real camera driver"), organized PointCloud2 encoding,
rcl_interfaces ParameterValue conversion, and small subscription collectors. Every wait
takes a timeout (through vantage_testlib.spin_until).
"""

from __future__ import annotations

import os
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Sequence, Tuple

# ----------------------------------------------------------------- Fast DDS large data
#
# The camera's 640x480 cloud is a 4.9 MB best-effort sample; the Rust nodes (RustDDS)
# talk to Fast DDS over UDP only (no shared memory), and a stock Fast DDS participant
# reads UDP with the OS default socket buffer (net.core.rmem_default, 208 KB here). The
# patched RustDDS paces its datagrams so that the stock buffer keeps up (upstream lost
# nearly every cloud: 1 of ~45 at 5 Hz); a 4 MB buffer, the DDS tuning the ROS 2 docs
# recommend for large messages, still gives margin on a busy machine, so the test peer
# uses it unless the caller configured Fast DDS.
# test_interop_camera.py::test_fastdds_subscriber_receives_camera_clouds checks both
# configurations, each in a subprocess.
#
# Fast DDS reads the profiles file when the process creates its first participant, so
# this must run before any rclpy.init: importing this module at collection does that.
REPO = Path(__file__).resolve().parents[2]
# The same profile users are told to load (README, "Large clouds and the stock tools").
LARGE_DATA_PROFILE = (REPO / "params" / "fastdds_large_data.xml").read_text()
PROFILE_VARS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
if not any(os.environ.get(v) for v in PROFILE_VARS):
    _profile = Path(tempfile.gettempdir()) / f"vantage_fastdds_large_data_{os.getuid()}.xml"
    if not _profile.is_file() or _profile.read_text() != LARGE_DATA_PROFILE:
        _tmp = _profile.with_suffix(f".{os.getpid()}.tmp")
        _tmp.write_text(LARGE_DATA_PROFILE)
        _tmp.replace(_profile)
    os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(_profile)

import numpy as np  # noqa: E402
from geometry_msgs.msg import Transform  # noqa: E402
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue  # noqa: E402
from sensor_msgs.msg import PointCloud2, PointField  # noqa: E402

import vantage_testlib as vtl  # noqa: E402

WORLD = "world"
CAMERA_FRAME = "camera_depth_optical_frame"
NODES = ("camera_sim", "stitcher", "grasp_synthesizer", "viewpoint_policy")
OPENING = 0.08  # grasp.opening default: the gripper's maximum opening, metres

# ----------------------------------------------------------------- rigid transforms


def quat_to_mat(x: float, y: float, z: float, w: float) -> np.ndarray:
    """3x3 rotation of a quaternion (normalized first)."""
    q = np.array([w, x, y, z], dtype=np.float64)
    n = np.linalg.norm(q)
    if not np.isfinite(n) or n < 1e-12:
        raise ValueError(f"bad quaternion {(x, y, z, w)}")
    w, x, y, z = q / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def mat_to_quat(r: np.ndarray) -> Tuple[float, float, float, float]:
    """(x, y, z, w) of a 3x3 rotation matrix (Shepperd's method)."""
    m = np.asarray(r, dtype=np.float64)
    tr = np.trace(m)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        w, x, y, z = 0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        w, x, y, z = (m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        w, x, y, z = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        w, x, y, z = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s
    return float(x), float(y), float(z), float(w)


def transform_to_mat(t: Transform) -> np.ndarray:
    """4x4 parent <- child of a geometry_msgs/Transform."""
    m = np.eye(4)
    r = t.rotation
    m[:3, :3] = quat_to_mat(r.x, r.y, r.z, r.w)
    m[:3, 3] = [t.translation.x, t.translation.y, t.translation.z]
    return m


def mat_to_transform(m: np.ndarray) -> Transform:
    t = Transform()
    t.translation.x, t.translation.y, t.translation.z = (float(v) for v in m[:3, 3])
    (t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w) = mat_to_quat(m[:3, :3])
    return t


def apply(m: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Points (N, 3) mapped by the 4x4 transform m."""
    return pts @ m[:3, :3].T + m[:3, 3]


def stamp_key(stamp) -> Tuple[int, int]:
    return (int(stamp.sec), int(stamp.nanosec))


# ----------------------------------------------------------------- TF listener


@dataclass
class _Link:
    parent: str
    is_static: bool
    # stamp (sec, nanosec) -> 4x4 parent <- child
    history: Dict[Tuple[int, int], np.ndarray] = field(default_factory=dict)

    def latest(self) -> Tuple[Tuple[int, int], np.ndarray]:
        k = max(self.history)
        return k, self.history[k]


class TfListener:
    """Subscribes /tf (default QoS) and /tf_static (reliable, transient local, as
    tf2_ros' static listener) on ``node`` and keeps every transform by child frame.

    ``lookup(target, source, stamp)`` composes target <- source; dynamic links use the
    transform at exactly ``stamp`` (the Rust camera publishes /tf with the cloud's
    stamp) or, with ``stamp=None``, the latest one.
    """

    def __init__(self, node):
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from tf2_msgs.msg import TFMessage

        self.links: Dict[str, _Link] = {}
        self.messages = {"/tf": 0, "/tf_static": 0}
        static_qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=100,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self._subs = [
            node.create_subscription(TFMessage, "/tf", lambda m: self._on(m, False, "/tf"), vtl.QOS_DEFAULT),
            node.create_subscription(
                TFMessage, "/tf_static", lambda m: self._on(m, True, "/tf_static"), static_qos
            ),
        ]

    def _on(self, msg, is_static: bool, topic: str) -> None:
        self.messages[topic] += 1
        for t in msg.transforms:
            child = t.child_frame_id.lstrip("/")
            parent = t.header.frame_id.lstrip("/")
            link = self.links.get(child)
            if link is None or link.parent != parent or link.is_static != is_static:
                link = self.links[child] = _Link(parent, is_static)
            if is_static:
                link.history.clear()
            link.history[stamp_key(t.header.stamp)] = transform_to_mat(t.transform)

    def frames(self) -> set:
        return set(self.links) | {l.parent for l in self.links.values()}

    def chain(self, target: str, source: str) -> List[str]:
        """Frames from source up to target (inclusive); KeyError if not connected."""
        out = [source]
        frame = source
        while frame != target:
            link = self.links.get(frame)
            if link is None:
                raise KeyError(f"no transform {target} <- {source}: frame {frame!r} has no parent")
            frame = link.parent
            if frame in out:
                raise KeyError(f"TF cycle through {frame!r}")
            out.append(frame)
        return out

    def lookup(self, target: str, source: str, stamp=None) -> np.ndarray:
        frames = self.chain(target, source)
        acc = np.eye(4)
        for child in frames[:-1]:
            link = self.links[child]
            if link.is_static or stamp is None:
                m = link.latest()[1]
            else:
                k = stamp_key(stamp)
                if k not in link.history:
                    raise KeyError(f"no transform {link.parent} -> {child} at {k}")
                m = link.history[k]
            acc = m @ acc
        return acc

    def can_lookup(self, target: str, source: str, stamp=None) -> bool:
        try:
            self.lookup(target, source, stamp)
            return True
        except KeyError:
            return False


# ----------------------------------------------------------------- viewsphere camera


def viewsphere_camera_pose(centre: Sequence[float], radius: float, azimuth: float, polar: float) -> np.ndarray:
    """world <- camera_depth_optical_frame on the viewsphere (docs/ARCHITECTURE.md):
    position centre + radius * (sin p cos a, sin p sin a, cos p), optical z towards the
    centre, +y the unit tangent of increasing polar angle (image-down towards the table),
    x = y cross z."""
    c = np.asarray(centre, dtype=np.float64)
    d = np.array([np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth), np.cos(polar)])
    z = -d
    y = np.array([np.cos(polar) * np.cos(azimuth), np.cos(polar) * np.sin(azimuth), -np.sin(polar)])
    x = np.cross(y, z)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, y, z
    m[:3, 3] = c + radius * d
    return m


# ----------------------------------------------------------------- ray casting


@dataclass
class Intrinsics:
    width: int = 320
    height: int = 240
    fx: float = 231.0
    fy: float = 231.0
    cx: float = 159.5
    cy: float = 119.5


def render_box_on_table(
    world_from_cam: np.ndarray,
    box_size: Sequence[float],
    box_centre_xy: Tuple[float, float] = (0.0, 0.0),
    yaw: float = 0.0,
    table_half_extent: float = 0.5,
    k: Intrinsics = Intrinsics(),
    max_range: float = 3.0,
) -> np.ndarray:
    """Ray-cast a box (size sx, sy, sz standing on z = 0 at ``box_centre_xy``, yawed)
    and a square table top (z = 0, |x|,|y| <= table_half_extent) from a pinhole camera.

    Returns an organized (height, width, 3) float32 array of points in the camera
    optical frame (z forward, x right, y down), NaN where a ray hits nothing.
    """
    u, v = np.meshgrid(np.arange(k.width), np.arange(k.height))
    dirs_cam = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones_like(u, dtype=np.float64)], axis=-1)
    dirs_cam = dirs_cam.reshape(-1, 3)
    r = world_from_cam[:3, :3]
    origin = world_from_cam[:3, 3]
    dirs_w = dirs_cam @ r.T  # not normalized: t is the optical depth z
    n = dirs_w.shape[0]
    t_best = np.full(n, np.inf)

    # Table plane z = 0.
    with np.errstate(divide="ignore", invalid="ignore"):
        t_tab = -origin[2] / dirs_w[:, 2]
    hit = t_tab > 0
    p = origin + t_tab[:, None] * dirs_w
    hit &= (np.abs(p[:, 0]) <= table_half_extent) & (np.abs(p[:, 1]) <= table_half_extent)
    t_best = np.where(hit, t_tab, t_best)

    # Box: slab test in the box frame.
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    centre = np.array([box_centre_xy[0], box_centre_xy[1], box_size[2] / 2.0])
    o_b = (origin - centre) @ rot
    d_b = dirs_w @ rot
    half = np.asarray(box_size, dtype=np.float64) / 2.0
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-half - o_b) / d_b
        t2 = (half - o_b) / d_b
    tmin = np.nanmax(np.minimum(t1, t2), axis=1)
    tmax = np.nanmin(np.maximum(t1, t2), axis=1)
    box_hit = (tmax >= tmin) & (tmin > 0)
    t_best = np.where(box_hit & (tmin < t_best), tmin, t_best)

    t_best[t_best > max_range] = np.inf
    pts = dirs_cam * t_best[:, None]
    pts[~np.isfinite(t_best)] = np.nan
    return pts.reshape(k.height, k.width, 3).astype(np.float32)


def organized_cloud(points_hw3: np.ndarray, frame_id: str, stamp=None, point_step: int = 16) -> PointCloud2:
    """An organized (height x width) little-endian float32 x,y,z PointCloud2,
    ``point_step`` 16 (x y z + 4 bytes padding, the RealSense / PCL layout), NaN = no
    return (is_dense False)."""
    h, w, _ = points_hw3.shape
    buf = np.zeros((h * w, point_step // 4), dtype="<f4")
    buf[:, :3] = points_hw3.reshape(-1, 3)
    msg = PointCloud2()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    msg.height, msg.width = h, w
    msg.fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1) for i, n in enumerate("xyz")]
    msg.is_bigendian = False
    msg.point_step = point_step
    msg.row_step = point_step * w
    msg.is_dense = False
    msg.data = buf.tobytes()
    return msg


# ----------------------------------------------------------------- parameters


def to_param_value(value) -> ParameterValue:
    """A Python value as an rcl_interfaces/ParameterValue (bool, int, float, str)."""
    pv = ParameterValue()
    if isinstance(value, bool):
        pv.type, pv.bool_value = ParameterType.PARAMETER_BOOL, value
    elif isinstance(value, int):
        pv.type, pv.integer_value = ParameterType.PARAMETER_INTEGER, value
    elif isinstance(value, float):
        pv.type, pv.double_value = ParameterType.PARAMETER_DOUBLE, value
    elif isinstance(value, str):
        pv.type, pv.string_value = ParameterType.PARAMETER_STRING, value
    else:
        raise TypeError(f"unsupported parameter value {value!r}")
    return pv


def from_param_value(pv: ParameterValue):
    """The Python value of a ParameterValue (None for PARAMETER_NOT_SET)."""
    t = pv.type
    return {
        ParameterType.PARAMETER_NOT_SET: lambda: None,
        ParameterType.PARAMETER_BOOL: lambda: pv.bool_value,
        ParameterType.PARAMETER_INTEGER: lambda: pv.integer_value,
        ParameterType.PARAMETER_DOUBLE: lambda: pv.double_value,
        ParameterType.PARAMETER_STRING: lambda: pv.string_value,
        ParameterType.PARAMETER_BYTE_ARRAY: lambda: list(pv.byte_array_value),
        ParameterType.PARAMETER_BOOL_ARRAY: lambda: list(pv.bool_array_value),
        ParameterType.PARAMETER_INTEGER_ARRAY: lambda: list(pv.integer_array_value),
        ParameterType.PARAMETER_DOUBLE_ARRAY: lambda: list(pv.double_array_value),
        ParameterType.PARAMETER_STRING_ARRAY: lambda: list(pv.string_array_value),
    }[t]()


def parameter(name: str, value) -> Parameter:
    return Parameter(name=name, value=to_param_value(value))


# ----------------------------------------------------------------- collectors


class Collector:
    """Keeps every message received on one subscription (in arrival order)."""

    def __init__(self, node, msg_type, topic: str, qos, raw: bool = False):
        self.msgs: list = []
        self.topic = topic
        self.sub = node.create_subscription(msg_type, topic, self.msgs.append, qos, raw=raw)

    def __len__(self) -> int:
        return len(self.msgs)

    @property
    def last(self):
        return self.msgs[-1] if self.msgs else None


def wait_matched_publishers(executor, node, topic: str, count: int = 1, timeout: float = 15.0) -> None:
    """Spin until ``topic`` has at least ``count`` publishers in the graph."""
    vtl.spin_until(
        executor,
        lambda: node.count_publishers(topic) >= count,
        timeout,
        desc=f"{count} publisher(s) of {topic}",
    )


def wait_matched_subscribers(executor, node, topic: str, count: int = 1, timeout: float = 15.0) -> None:
    vtl.spin_until(
        executor,
        lambda: node.count_subscribers(topic) >= count,
        timeout,
        desc=f"{count} subscriber(s) of {topic}",
    )


def world_box_footprint(points: np.ndarray, centre_xy, yaw: float) -> np.ndarray:
    """Points (N, 3) in the frame of a box at ``centre_xy`` yawed by ``yaw`` (z kept)."""
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return (points - np.array([centre_xy[0], centre_xy[1], 0.0])) @ rot


# ----------------------------------------------------------------- staggered start


class NodeSets:
    """Several NodeSets (one per node) behaving as one for assert_alive()."""

    def __init__(self, sets):
        self.sets = list(sets)

    def assert_alive(self) -> None:
        for s in self.sets:
            s.assert_alive()

    @property
    def names(self):
        return [n for s in self.sets for n in s.names]

    def __getitem__(self, name):
        for s in self.sets:
            if name in s.names:
                return s[name]
        raise KeyError(name)


def start_staggered(start_nodes, names, delay: float = 0.5, **kw) -> NodeSets:
    """start_nodes() one node at a time, ``delay`` seconds apart.

    Why: with the rclpy peer already up, starting several Rust nodes at the same
    instant leaves some of them undiscovered by the Fast DDS peer for tens of seconds
    in about half the runs (neither their node names nor their endpoints appear; the
    nodes run and see each other). The launch scripts and these tests therefore start
    the nodes a fraction of a second apart (6 of 6 starts discovered at 0.5 s).
    """
    sets = []
    for i, name in enumerate(names):
        if i:
            time.sleep(delay)
        overrides = {name: kw["params_overrides"][name]} if name in kw.get("params_overrides", {}) else None
        sets.append(start_nodes([name], params_overrides=overrides))
    return NodeSets(sets)


def check_grasp_on_box(grasp, box, centre_xy, yaw, threshold: float, tol: float = 0.004) -> str:
    """Assert the grasp is an antipodal grasp of the box standing on the table at
    centre_xy (yawed): contacts on two opposite side faces, TCP inside the footprint
    between them, width = the box's extent along the closing axis, within the opening,
    quality >= threshold. Returns a description for messages."""
    pts = np.array(
        [
            [grasp.contact_a.x, grasp.contact_a.y, grasp.contact_a.z],
            [grasp.contact_b.x, grasp.contact_b.y, grasp.contact_b.z],
            [grasp.pose.pose.position.x, grasp.pose.pose.position.y, grasp.pose.pose.position.z],
        ]
    )
    local = world_box_footprint(pts, centre_xy, yaw)
    a, b, tcp = local
    half = np.array([box[0] / 2, box[1] / 2])
    desc = (
        f"contacts (box frame) {a.round(4)} {b.round(4)}, tcp {tcp.round(4)}, width {grasp.width:.4f}, "
        f"quality {grasp.quality:.2f}, frame {grasp.pose.header.frame_id!r}"
    )
    assert grasp.pose.header.frame_id == "world", desc
    # Opposite side faces: along one horizontal box axis the contacts sit at -h and +h.
    axis = int(np.argmax(np.abs(a[:2] - b[:2])))
    assert abs(abs(a[axis]) - half[axis]) < tol and abs(abs(b[axis]) - half[axis]) < tol, desc
    assert np.sign(a[axis]) == -np.sign(b[axis]), desc
    other = 1 - axis
    for c in (a, b):
        assert abs(c[other]) <= half[other] + tol and -tol <= c[2] <= box[2] + tol, f"contact off the face: {desc}"
    assert (np.abs(tcp[:2]) <= half + tol).all() and 0.0 <= tcp[2] <= box[2] + tol, f"TCP outside the box: {desc}"
    assert np.allclose(tcp, (a + b) / 2, atol=1e-3), f"TCP is midway between the contacts: {desc}"
    assert abs(grasp.width - np.linalg.norm(pts[0] - pts[1])) < 1e-4, desc
    assert abs(grasp.width - 2 * half[axis]) < 2 * tol, desc
    assert 0.0 < grasp.width <= OPENING, desc
    assert threshold <= grasp.quality <= 180.0, desc
    q = grasp.pose.pose.orientation
    r = quat_to_mat(q.x, q.y, q.z, q.w)
    approach = np.array([grasp.approach.x, grasp.approach.y, grasp.approach.z])
    assert np.allclose(r[:, 2], approach, atol=1e-3), f"approach is the pose's z axis: {desc}"
    closing = (pts[1] - pts[0]) / grasp.width
    assert abs(np.dot(r[:, 1], closing)) > 0.999, f"the pose's y is the closing axis: {desc}"
    for n, c in ((grasp.normal_a, a), (grasp.normal_b, b)):
        n_local = world_box_footprint(np.array([[n.x, n.y, n.z]]), (0.0, 0.0), yaw)[0]
        assert np.sign(n_local[axis]) == np.sign(c[axis]) and abs(n_local[axis]) > 0.9, f"normals point out: {desc}"
    return desc
