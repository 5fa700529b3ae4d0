# Copyright 2026 grasp_planner_ros maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""Build small rosbag2 bags of meshes and polygons for the bag tool tests and benchmark."""

from dataclasses import dataclass

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Point32, PolygonStamped
import numpy as np
from rclpy.serialization import serialize_message
from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                QosReliability, QosTime)
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores
from scipy.spatial import ConvexHull
from shape_msgs.msg import Mesh, MeshTriangle
from std_msgs.msg import String

__all__ = [
    'Record', 'polygon_msg', 'mesh_msg', 'random_polygon', 'random_mesh', 'bumpy_mesh',
    'write_bag',
    'read_bag', 'mixed_records', 'LATCHED_QOS', 'MESH_TOPIC', 'POLYGON_TOPIC',
]

MESH_TOPIC = '/object_mesh'
POLYGON_TOPIC = '/object_polygon'

_ZERO = QosTime(sec=0, nsec=0)
#: What ``ros2 bag record`` stores for a latched (reliable, transient local) publisher.
LATCHED_QOS = Qos(
    history=QosHistory.KEEP_LAST, depth=1, reliability=QosReliability.RELIABLE,
    durability=QosDurability.TRANSIENT_LOCAL, deadline=_ZERO, lifespan=_ZERO,
    liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=_ZERO,
    avoid_ros_namespace_conventions=False)


@dataclass(frozen=True)
class Record:
    """One bag message: topic, type name, log time (ns) and raw CDR bytes."""

    topic: str
    msgtype: str
    stamp: int
    data: bytes


def _time(ns):
    return Time(sec=ns // 10**9, nanosec=ns % 10**9)


def polygon_msg(points, frame_id='object', stamp_ns=0):
    """Return a PolygonStamped of (n, 2) or (n, 3) *points* (float32 on the wire)."""
    msg = PolygonStamped()
    msg.header.frame_id = frame_id
    msg.header.stamp = _time(stamp_ns)
    pts = np.asarray(points, dtype=np.float64)
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    msg.polygon.points = [Point32(x=float(x), y=float(y), z=float(z)) for x, y, z in pts]
    return msg


def mesh_msg(vertices, triangles):
    """Return a shape_msgs Mesh of (n, 3) *vertices* and (m, 3) *triangles*."""
    msg = Mesh()
    msg.vertices = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in vertices]
    msg.triangles = [MeshTriangle(vertex_indices=[int(i) for i in t]) for t in triangles]
    return msg


def random_polygon(rng, n):
    """Return (n, 2) vertices of a random convex-ish polygon (star-shaped about 0), metres."""
    angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, n))
    radii = rng.uniform(0.9, 1.1) * (1.0 + 0.05 * rng.standard_normal(n))
    scale = rng.uniform(0.05, 0.2, 2)
    return np.column_stack([scale[0] * radii * np.cos(angles),
                            scale[1] * radii * np.sin(angles)])


def random_mesh(rng, n):
    """Return ((n, 3) vertices, (m, 3) triangles) of a random ellipsoid hull, metres."""
    pts = rng.standard_normal((n, 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    pts *= rng.uniform(0.03, 0.1, 3)
    return pts, ConvexHull(pts).simplices


def bumpy_mesh(rng, subdivisions=5):
    """
    Return ((n, 3) vertices, (m, 3) triangles) of a random bumpy, non-convex blob, metres.

    An icosphere (10242 vertices at 5 subdivisions) with random smooth radial bumps and
    axis scales, so only part of the vertices lie on the convex hull, as in a scan.
    """
    import trimesh
    ico = trimesh.creation.icosphere(subdivisions=subdivisions)
    d = np.asarray(ico.vertices, dtype=np.float64)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    freq = rng.uniform(2.0, 6.0, 3)
    phase = rng.uniform(0.0, 2.0 * np.pi, 3)
    bump = 1.0 + 0.15 * np.prod(np.sin(freq * d + phase), axis=1)
    verts = d * bump[:, None] * rng.uniform(0.03, 0.1, 3)
    return verts, np.asarray(ico.faces)


def mixed_records(rng, count=12, start_ns=1_700_000_000_000_000_000, step_ns=200_000_000,
                  bad=True):
    """
    Return bag records alternating polygons and meshes, plus bad ones when *bad*.

    The bad ones: a collinear (degenerate) polygon, a mesh with a NaN vertex, a mesh with
    an out-of-range triangle index, bytes that are not CDR of the type, an empty mesh; and
    a String on another topic that must be copied through.
    """
    recs = []
    stamp = start_ns
    for i in range(count):
        if i % 2 == 0:
            msg = polygon_msg(random_polygon(rng, 12), stamp_ns=stamp)
            recs.append(Record(POLYGON_TOPIC, 'geometry_msgs/msg/PolygonStamped', stamp,
                               serialize_message(msg)))
        else:
            verts, tris = random_mesh(rng, 40)
            recs.append(Record(MESH_TOPIC, 'shape_msgs/msg/Mesh', stamp,
                               serialize_message(mesh_msg(verts, tris))))
        stamp += step_ns
    if bad:
        line = polygon_msg([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]], stamp_ns=stamp)
        nan_v, nan_t = random_mesh(rng, 10)
        nan_v[3, 1] = np.nan
        idx_v, idx_t = random_mesh(rng, 10)
        idx_t = np.array(idx_t)
        idx_t[0, 0] = 99
        bad_recs = [
            (POLYGON_TOPIC, 'geometry_msgs/msg/PolygonStamped', serialize_message(line)),
            (MESH_TOPIC, 'shape_msgs/msg/Mesh', serialize_message(mesh_msg(nan_v, nan_t))),
            (MESH_TOPIC, 'shape_msgs/msg/Mesh', serialize_message(mesh_msg(idx_v, idx_t))),
            (MESH_TOPIC, 'shape_msgs/msg/Mesh', b'\x00\x01\x00\x00\xff\xff\xff\x7f'),
            (MESH_TOPIC, 'shape_msgs/msg/Mesh', serialize_message(Mesh())),
            ('/notes', 'std_msgs/msg/String', serialize_message(String(data='hello'))),
        ]
        # Interleave them with the good ones, keeping log times increasing.
        for k, (topic, msgtype, data) in enumerate(bad_recs):
            pos = min(2 * k + 1, len(recs))
            t = (recs[pos - 1].stamp + recs[pos].stamp) // 2 if pos < len(recs) else stamp
            recs.insert(pos, Record(topic, msgtype, t, data))
            stamp += step_ns
    return recs


def write_bag(path, storage, records, qos=(LATCHED_QOS,)):
    """Write *records* (in order) to a new bag at *path*; return the path."""
    store = get_typestore(Stores.ROS2_JAZZY)
    conns = {}
    with Writer(path, version=8, storage_plugin=StoragePlugin[storage.upper()]) as writer:
        for rec in records:
            key = (rec.topic, rec.msgtype)
            if key not in conns:
                conns[key] = writer.add_connection(
                    rec.topic, rec.msgtype, typestore=store, serialization_format='cdr',
                    offered_qos_profiles=list(qos))
            writer.write(conns[key], rec.stamp, rec.data)
    return path


def read_bag(path):
    """Return the records of the bag at *path*, in log time order."""
    with Reader(path) as reader:
        return [Record(c.topic, c.msgtype, t, bytes(d)) for c, t, d in reader.messages()]
