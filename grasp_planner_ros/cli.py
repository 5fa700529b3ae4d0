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
Command line: ``grasp-planner plan INPUT ...`` (and the bag tools when installed).

Exit status: 0 on success, 2 on bad input or usage (one line on stderr, no traceback).
"""

import argparse
import json
import sys

from .core.errors import GraspPlanningError
from .core.shapes import BUILTINS_2D, BUILTINS_3D

__all__ = ['main', 'build_parser', 'format_text']

PROG = 'grasp-planner'


def _builtin_help():
    names = ', '.join(sorted(BUILTINS_2D)) + '; 3-D: ' + ', '.join(sorted(BUILTINS_3D))
    return names


def build_parser():
    """Return the argparse parser with every subcommand."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        description='Optimum force-closure grasps after Mirtich and Canny: the maximum chord '
                    '(two fingers, 2-D), the largest circumscribing equilateral triangle '
                    '(three fingers, 2-D) and prism (three fingers, 3-D), with the quality '
                    'measures Q1 and Q2.')
    subparsers = parser.add_subparsers(dest='command', metavar='COMMAND')
    subparsers.required = True
    plan = subparsers.add_parser(
        'plan', help='plan the optimum grasp of one shape',
        description='Plan the optimum grasp of a polygon, point set or mesh and print it. '
                    "Coordinates are reported in the input's own frame and units.")
    plan.add_argument(
        'input', metavar='INPUT',
        help='a CSV or whitespace text file of "x y" (or "x y z") rows, one header row '
             'allowed; a JSON file holding a list of [x, y] or {"points": [...]}; a .npy '
             'array; a mesh file trimesh loads (STL, OBJ, PLY, OFF, GLB); or builtin:NAME '
             f'with NAME one of 2-D: {_builtin_help()}')
    add_planning_options(plan)
    plan.add_argument('--format', choices=('text', 'json'), default='text',
                      help='output format: a short human summary (default) or one JSON '
                           'object')
    plan.add_argument('--plot', metavar='FILE.png',
                      help='also write a picture of the shape, hull, contacts, friction '
                           'cones, chord or triangle, and center of grip')
    plan.set_defaults(func=_cmd_plan)
    try:
        from .ros import bagtools
    except ImportError:   # rosbags or rclpy missing: the bag commands are an install extra
        bagtools = None
    if bagtools is not None:
        bagtools.register_subcommands(subparsers)
    return parser


def add_planning_options(parser):
    """Add --fingers, --friction and --norm to *parser* (shared with the bag tools)."""
    parser.add_argument('--fingers', type=int, choices=(2, 3), default=3,
                        help='number of fingers: 2 (maximum chord, planar shapes only) or 3 '
                             '(equilateral triangle or prism); default 3')
    parser.add_argument('--friction', type=float, default=0.5, metavar='MU',
                        help='Coulomb friction coefficient mu >= 0; default 0.5')
    parser.add_argument('--norm', choices=('l1', 'linf'), default='l1',
                        help='finger-force norm for Q1 and Q2: l1 (sum of normal forces, '
                             'default) or linf (largest normal force)')


def _fmt_vec(vec):
    return '(' + ', '.join(f'{x:.6g}' for x in vec) + ')'


def format_text(result):
    """Return a short human summary of a :class:`GraspResult`."""
    lines = [f'{result.fingers}-finger {result.dimension}-D grasp, category {result.category}, '
             f'{result.hull_vertices} hull vertices, {result.elapsed_ms:.2f} ms']
    for i, (c, n) in enumerate(zip(result.contacts, result.normals), start=1):
        lines.append(f'  finger {i}: contact {_fmt_vec(c)} push {_fmt_vec(n)}')
    lines.append(f'  center of grip {_fmt_vec(result.grip_center)}')
    if result.fingers == 2:
        lines.append(f'  chord length {result.chord_length:.6g}')
    else:
        lines.append(f'  outer side s_o {result.outer_side:.6g}, '
                     f'inner side s_i {result.inner_side:.3g}')
    if result.prism_axis is not None:
        lines.append(f'  prism axis {_fmt_vec(result.prism_axis)}')
    lines.append(f'  Q1 {result.q1:.6g}, Q2 {result.q2:.6g} '
                 f'(mu {result.friction:g}, {result.norm} norm), '
                 f'force closure: {"yes" if result.force_closure else "no"}')
    lines.append(f'  {result.note}')
    return '\n'.join(lines)


def _cmd_plan(args):
    from .core.planner import plan_grasp
    from .core.shapes import load_shape
    shape = load_shape(args.input)
    result = plan_grasp(shape, fingers=args.fingers, friction=args.friction, norm=args.norm)
    if args.plot:
        from .plotting import plot_grasp
        plot_grasp(shape, result, args.plot)
    if args.format == 'json':
        print(json.dumps(result.to_dict()))
    else:
        print(format_text(result))
    return 0


def main(argv=None):
    """Run the command line; return the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except GraspPlanningError as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr)
        return 2
    except OSError as exc:
        print(f'{PROG}: error: {exc.strerror or exc}: {exc.filename or ""}'.rstrip(': '),
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f'{PROG}: interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
