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

"""
Offline bag planning throughput against the core's planning rate for the same messages.

For 200-vertex polygons and 10k-vertex meshes (the rocker arm of ``../shared/meshes`` in
random orientations when present, and synthetic bumpy blobs), measures messages per second
of

- the core: :func:`plan_grasp` on the arrays;
- the node's code: :func:`plan_from_message` on deserialised messages;
- ``grasp-planner bag`` (:func:`plan_bag`) end to end, for MCAP and sqlite3: read the bag,
  deserialise, plan, serialise, write and move into place.

The target is that bag reading and writing add at most 10 % to the node's code.  Each timing
is the best of ``--repeats`` passes, interleaved so a busy machine slows all alike.  Writes
``docs/bench_bag.md``.  Usage: ``python benchmarks/bench_bag.py [--quick]``.
"""

import argparse
from importlib.metadata import version
import os
import platform
import shutil
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', 'test'))

from bag_helpers import (bumpy_mesh, mesh_msg, MESH_TOPIC, polygon_msg,  # noqa: E402
                         POLYGON_TOPIC, random_polygon, Record, write_bag)
from builtin_interfaces.msg import Time  # noqa: E402
from geometry_msgs.msg import PolygonStamped  # noqa: E402
from grasp_planner_ros import plan_grasp  # noqa: E402
from grasp_planner_ros.ros.bag import BAG_VERSION, plan_bag  # noqa: E402
from grasp_planner_ros.ros.bagio import (MARKERS_TYPE, MESH_TYPE, POLYGON_TYPE,  # noqa: E402
                                         POSES_TYPE, STORAGES)
from grasp_planner_ros.ros.conversions import (arrays_from_mesh, plan_from_message,  # noqa: E402
                                               points_from_polygon)
from grasp_planner_ros.ros.params import default_config  # noqa: E402
import numpy as np  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402
from shape_msgs.msg import Mesh  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

ROCKER = os.path.join(HERE, '..', '..', 'shared', 'meshes', 'rocker-arm.obj')
RESULTS = os.path.join(HERE, '..', 'docs', 'bench_bag.md')
START_NS = 1_700_000_000_000_000_000
STEP_NS = 100_000_000
#: Allowed slowdown of ``plan_bag`` against plan_from_message alone.
TARGET_OVERHEAD = 0.10
#: CPU time of this process: other jobs on a shared machine disturb it far less than wall time.
CLOCK = time.process_time


def polygon_set(rng, count, vertices=200):
    """Return bag records of *count* random polygons of *vertices* points."""
    return [Record(POLYGON_TOPIC, POLYGON_TYPE, START_NS + i * STEP_NS,
                   serialize_message(polygon_msg(random_polygon(rng, vertices),
                                                 stamp_ns=START_NS + i * STEP_NS)))
            for i in range(count)]


def mesh_set(rng, count, source):
    """Return bag records of *count* meshes: 'rocker' (randomly rotated) or 'bumpy'."""
    if source == 'rocker':
        import trimesh
        base = trimesh.load(ROCKER, force='mesh', process=False)
        verts0, faces = np.asarray(base.vertices), np.asarray(base.faces)
        verts0 = (verts0 - verts0.mean(axis=0)) * (0.2 / np.ptp(verts0, axis=0).max())
    records = []
    for i in range(count):
        if source == 'rocker':
            verts = Rotation.random(random_state=rng.integers(2**31)).apply(verts0)
            tris = faces
        else:
            verts, tris = bumpy_mesh(rng)
        records.append(Record(MESH_TOPIC, MESH_TYPE, START_NS + i * STEP_NS,
                              serialize_message(mesh_msg(verts, tris))))
    return records


def time_core(records, cfg):
    """Seconds for plan_grasp on the arrays of every record (conversion excluded)."""
    shapes = []
    for rec in records:
        if rec.msgtype == MESH_TYPE:
            vertices, triangles = arrays_from_mesh(deserialize_message(rec.data, Mesh))
            shapes.append(vertices[np.unique(triangles)])
        else:
            shapes.append(points_from_polygon(deserialize_message(rec.data,
                                                                  PolygonStamped))[:, :2])
    start = CLOCK()
    for shape in shapes:
        plan_grasp(shape, fingers=cfg.fingers, friction=cfg.friction, norm=cfg.norm)
    return CLOCK() - start


def time_node_code(records, cfg):
    """
    Seconds for what the node does per message, without DDS.

    Returns ``(plan, pipeline)``: plan_from_message alone, and deserialising the CDR bytes
    into the rclpy message + plan_from_message + serialising the PoseArray and MarkerArray
    (the live node's subscription and publishers do the same (de)serialisation).
    """
    plan = pipeline = 0.0
    for rec in records:
        t0 = CLOCK()
        if rec.msgtype == MESH_TYPE:
            msg = deserialize_message(rec.data, Mesh)
            header = Header(frame_id=cfg.mesh_frame_id,
                            stamp=Time(sec=rec.stamp // 10**9, nanosec=rec.stamp % 10**9))
        else:
            msg, header = deserialize_message(rec.data, PolygonStamped), None
        t1 = CLOCK()
        out = plan_from_message(msg, cfg, header)
        t2 = CLOCK()
        serialize_message(out.poses)
        serialize_message(out.markers)
        t3 = CLOCK()
        plan += t2 - t1
        pipeline += t3 - t0
    return plan, pipeline


def time_bag(bag, workdir, cfg):
    """CPU seconds for plan_bag end to end, and its summary."""
    out = os.path.join(workdir, 'out')
    shutil.rmtree(out, ignore_errors=True)
    start = CLOCK()
    summary = plan_bag(bag, out, config=cfg, warn=lambda text: None)
    elapsed = CLOCK() - start
    shutil.rmtree(out)
    return elapsed, summary


def bag_outputs(records, cfg):
    """Return the serialised (PoseArray, MarkerArray) of every record, planned once."""
    outputs = []
    for rec in records:
        cls = Mesh if rec.msgtype == MESH_TYPE else PolygonStamped
        header = None
        if cls is Mesh:
            header = Header(frame_id=cfg.mesh_frame_id,
                            stamp=Time(sec=rec.stamp // 10**9, nanosec=rec.stamp % 10**9))
        out = plan_from_message(deserialize_message(rec.data, cls), cfg, header)
        outputs.append((serialize_message(out.poses), serialize_message(out.markers)))
    return outputs


def time_bag_io(bag, workdir, storage, outputs):
    """
    CPU seconds for the bag reading and writing of a plan_bag run alone.

    Opens the input, reads every message, writes it and its two (precomputed) outputs to a
    new bag of *storage*, closes it and moves it into place, as plan_bag does.
    """
    from rosbags.rosbag2 import Reader, StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    out = os.path.join(workdir, 'io')
    final = out + '-final'
    shutil.rmtree(final, ignore_errors=True)
    start = CLOCK()
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as reader, Writer(out, version=BAG_VERSION,
                                       storage_plugin=StoragePlugin[storage.upper()]) as writer:
        copies = {c.id: writer.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data,
                                              rihs01=c.digest)
                  for c in reader.connections}
        poses = writer.add_connection('/p', POSES_TYPE, typestore=store)
        markers = writer.add_connection('/m', MARKERS_TYPE, typestore=store)
        for (conn, stamp, data), (pose_data, marker_data) in zip(reader.messages(), outputs):
            writer.write(copies[conn.id], stamp, data)
            writer.write(poses, stamp, pose_data)
            writer.write(markers, stamp, marker_data)
    os.rename(out, final)
    elapsed = CLOCK() - start
    shutil.rmtree(final)
    return elapsed


def run_set(name, records, repeats, workdir, cfg):
    """Measure one message set; return a list of result rows."""
    bags = {}
    for storage in STORAGES:
        bags[storage] = os.path.join(workdir, f'{name}-{storage}')
        write_bag(bags[storage], storage, records)
    best = {'core': np.inf, 'node': np.inf, 'pipeline': np.inf, **{s: np.inf for s in bags}}
    io = {s: np.inf for s in bags}
    outputs = bag_outputs(records, cfg)
    for _ in range(repeats):
        best['core'] = min(best['core'], time_core(records, cfg))
        plan, pipeline = time_node_code(records, cfg)
        best['node'] = min(best['node'], plan)
        best['pipeline'] = min(best['pipeline'], pipeline)
        for storage, bag in bags.items():
            elapsed, summary = time_bag(bag, workdir, cfg)
            assert summary.planned == len(records), summary.lines()
            best[storage] = min(best[storage], elapsed)
            io[storage] = min(io[storage], time_bag_io(bag, workdir, storage, outputs))
    n = len(records)
    size = sum(len(r.data) for r in records) / n
    rows = []
    for storage in bags:
        rows.append({
            'set': name, 'messages': n, 'kib': size / 1024, 'storage': storage,
            'core': n / best['core'], 'node': n / best['node'],
            'pipeline': n / best['pipeline'], 'bag': n / best[storage],
            'overhead': best[storage] / best['pipeline'] - 1.0,
            'overhead_core': best[storage] / best['core'] - 1.0,
            'io': io[storage], 'io_share': io[storage] / best['pipeline'],
        })
    for row in rows:
        print(f"{row['set']:<28} {row['storage']:<8} core {row['core']:8.1f}/s  "
              f"plan_from_message {row['node']:8.1f}/s  pipeline {row['pipeline']:8.1f}/s  "
              f"bag {row['bag']:8.1f}/s  overhead {100 * row['overhead']:+.1f} %  "
              f"bag I/O {100 * row['io_share']:.1f} %", flush=True)
    return rows


def write_results(rows, args):
    """Write the markdown table of *rows* to :data:`RESULTS`."""
    lines = [
        '# Offline bag planning throughput (`grasp-planner bag`)',
        '',
        'Generated by `benchmarks/bench_bag.py`'
        + (' --quick' if args.quick else '') + f' on {time.strftime("%Y-%m-%d")}: '
        f'{platform.python_implementation()} {platform.python_version()}, '
        f'{os.cpu_count()} cores (shared with other jobs), rosbags {version("rosbags")}, '
        f'best of {args.repeats} interleaved passes.',
        '',
        'Messages per second of CPU time of the benchmark process (`time.process_time`, '
        'which other jobs on a shared machine disturb far less than wall time).  *core*: '
        "`plan_grasp` on the arrays.  *plan_from_message*: the node's conversion + core on "
        'deserialised messages.  *node pipeline*: what the live node does per message '
        'without DDS: deserialise the CDR into the rclpy message, `plan_from_message`, '
        'serialise the PoseArray and MarkerArray.  *bag*: `plan_bag` end to end (open, read, '
        'deserialise, plan, serialise, write the input and both outputs, close, move into '
        'place).  *end-to-end overhead*: bag time over node pipeline time, minus one.  '
        '*bag I/O*: the reading and writing of such a run alone (rosbags Reader and Writer, '
        'same messages, same storage, outputs precomputed), as a share of the node pipeline '
        f'time: what the bag adds; target <= {100 * TARGET_OVERHEAD:.0f} %.',
        '',
        '| messages | n | KiB/msg | storage | core /s | plan_from_message /s | '
        'node pipeline /s | bag /s | end-to-end overhead | bag I/O | target | vs core |',
        '|---|---|---|---|---|---|---|---|---|---|---|---|',
    ]
    for r in rows:
        ok = 'met' if r['io_share'] <= TARGET_OVERHEAD else 'MISSED'
        lines.append(
            f"| {r['set']} | {r['messages']} | {r['kib']:.1f} | {r['storage']} | "
            f"{r['core']:.1f} | {r['node']:.1f} | {r['pipeline']:.1f} | {r['bag']:.1f} | "
            f"{100 * r['overhead']:+.1f} % | {100 * r['io_share']:.1f} % | {ok} | "
            f"{100 * r['overhead_core']:+.1f} % |")
    lines.append('')
    with open(RESULTS, 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines))
    print(f'wrote {RESULTS}')


def main(argv=None):
    """Run the benchmark and write the results table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--quick', action='store_true', help='fewer messages and passes')
    parser.add_argument('--repeats', type=int, default=None, help='passes (default 3, quick 1)')
    args = parser.parse_args(argv)
    if args.repeats is None:
        args.repeats = 1 if args.quick else 3
    rng = np.random.default_rng(2026)
    cfg = default_config()
    n_poly, n_mesh = (50, 2) if args.quick else (300, 8)
    sets = [('200-vertex polygons', polygon_set(rng, n_poly))]
    if os.path.isfile(ROCKER):
        sets.append(('10k-vertex rocker arm meshes', mesh_set(rng, n_mesh, 'rocker')))
    sets.append(('10k-vertex bumpy meshes', mesh_set(rng, n_mesh, 'bumpy')))
    rows = []
    workdir = tempfile.mkdtemp(prefix='bench_bag-')
    try:
        for name, records in sets:
            rows += run_set(name, records, args.repeats, workdir, cfg)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    write_results(rows, args)
    return 0


if __name__ == '__main__':
    sys.exit(main())
