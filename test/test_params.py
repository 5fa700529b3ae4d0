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
The parameter schema and its consumers: the node, PlannerConfig, the bag tool, the YAML.

The central test sets boundary values of every parameter on a real rclpy node (at start-up
and with ``set_parameters``), in :class:`PlannerConfig` through ``config_from_parameters``
(what the bag tool's ``--params-file`` does) and on the bag tool's command line, and
requires the same verdict from each.
"""

from dataclasses import fields, replace
import math
import os

from grasp_planner_ros.core.errors import GraspPlanningError, InvalidParameterError
from grasp_planner_ros.core.outliers import remove_outliers
from grasp_planner_ros.core.validation import FINGER_COUNTS, MAX_NEIGHBOURS, NORMS
from grasp_planner_ros.ros import bag
from grasp_planner_ros.ros.node import GraspPlannerNode
from grasp_planner_ros.ros.params import (config_from_options, config_from_parameters,
                                          default_config, PARAMETER_FIELDS, PARAMETERS,
                                          parameters_from_config, PlannerConfig,
                                          read_parameter_file, SCHEMA)
import numpy as np
import pytest
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.parameter import Parameter
# ros_helpers sets ROS_DOMAIN_ID and localhost-only discovery on import, before rclpy.init.
from ros_helpers import unique_namespace
import yaml

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
YAML_PATH = os.path.join(REPO, 'config', 'grasp_planner.yaml')
CONFIG_SPECS = [s for s in PARAMETERS if s.field]


# -- the YAML file ---------------------------------------------------------------------------

def _yaml_parameters():
    with open(YAML_PATH, encoding='utf-8') as stream:
        return yaml.safe_load(stream)['/**']['ros__parameters']


@pytest.mark.parametrize('name, value', sorted(_yaml_parameters().items()))
def test_yaml_key_is_in_schema_typed_in_range_and_the_default(name, value):
    assert name in SCHEMA, f'{name} in {YAML_PATH} is not a parameter of the schema'
    spec = SCHEMA[name]
    if spec.kind is tuple:                      # a double array: a YAML list of floats
        assert type(value) is list and all(type(v) is float for v in value), (name, value)
        value = tuple(value)
    assert type(value) is spec.kind, f'{name}: {value!r} is not a {spec.kind.__name__}'
    assert spec.validate(value) == value        # in range, allowed, passes the rule
    assert value == spec.default, f'{name}: YAML {value!r} != schema default {spec.default!r}'


def test_yaml_sets_every_config_parameter():
    assert set(_yaml_parameters()) == set(PARAMETER_FIELDS)
    assert read_parameter_file(YAML_PATH) == parameters_from_config(PlannerConfig())
    assert config_from_parameters(read_parameter_file(YAML_PATH)) == PlannerConfig()


def test_yaml_check_can_fail(tmp_path):
    """The YAML rules above reject what they should (an unknown key, a bad type, a range)."""
    for name, value in [('friction_coefficient', 1), ('planarity_tolerance', 0.75),
                        ('fingers', '3'), ('max_vertices', 2)]:
        with pytest.raises(InvalidParameterError, match=name):
            SCHEMA[name].validate(value)
    assert 'friction' not in SCHEMA       # a PlannerConfig field name, not a parameter


# -- PlannerConfig and the descriptors come from the schema -------------------------------

def test_planner_config_is_generated_from_the_schema():
    assert [f.name for f in fields(PlannerConfig)] == [s.field for s in CONFIG_SPECS]
    assert [f.default for f in fields(PlannerConfig)] == [s.default for s in CONFIG_SPECS]
    assert all(f.type is s.kind for f, s in zip(fields(PlannerConfig), CONFIG_SPECS))
    for spec in CONFIG_SPECS:
        assert spec.name in PlannerConfig.__doc__ and spec.description in PlannerConfig.__doc__


def test_core_rules_are_the_schema_rules():
    assert SCHEMA['fingers'].choices == FINGER_COUNTS
    assert SCHEMA['force_norm'].choices == NORMS
    assert SCHEMA['friction_coefficient'].bounds() == (0.0, math.inf)
    assert SCHEMA['cloud_outlier_neighbours'].bounds() == (1, MAX_NEIGHBOURS)
    # The filter's own checks are the schema's rules, so node and core cannot disagree.
    for name, good, bad in (('cloud_outlier_neighbours', (1, MAX_NEIGHBOURS),
                             (0, MAX_NEIGHBOURS + 1)),
                            ('cloud_outlier_std_ratio', (1e-300, 1e300), (0.0, math.inf))):
        for value in good:
            SCHEMA[name].validate(value)
            remove_outliers(np.zeros((3, 3)), **{name.split('_', 2)[2]: value})
        for value in bad:
            with pytest.raises(InvalidParameterError):
                SCHEMA[name].validate(value)
            with pytest.raises(InvalidParameterError):
                remove_outliers(np.zeros((3, 3)), **{name.split('_', 2)[2]: value})


def test_config_round_trip_and_names():
    config = PlannerConfig(fingers=2, friction=0.25, norm='linf', mesh_frame_id='obj',
                           max_vertices=50, publish_markers=False, marker_scale=0.1)
    assert config_from_parameters(parameters_from_config(config)) == config
    assert PlannerConfig(norm='LINF').norm == 'linf'
    assert type(PlannerConfig(friction=1).friction) is float     # a Python object: coerced
    with pytest.raises(InvalidParameterError, match='friction_coefficient'):
        config_from_parameters({'friction_coefficient': -1.0})
    # ROS types, as rclpy enforces them: a double parameter takes no integer.
    with pytest.raises(InvalidParameterError, match=r'write 1\.0'):
        config_from_parameters({'friction_coefficient': 1})
    assert config_from_parameters({'use_sim_time': True}) == PlannerConfig()


@pytest.mark.parametrize('field, value', [
    ('fingers', 4), ('fingers', 2.0), ('friction', -0.1), ('friction', math.inf),
    ('norm', 'l2'), ('mesh_frame_id', ''), ('mesh_frame_id', ' map'), ('max_vertices', 2),
    ('planarity_tolerance', math.nan), ('planarity_tolerance', 1.0), ('marker_scale', -1.0),
    ('publish_markers', 1), ('input_queue_depth', 0), ('mesh_file', None)])
def test_config_rejects(field, value):
    with pytest.raises(InvalidParameterError, match=field.split('_')[0]):
        replace(PlannerConfig(), **{field: value})


def test_read_parameter_file_precedence(tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_text('/**:\n  ros__parameters:\n    fingers: 2\n    force_norm: linf\n'
                    'gp:\n  ros__parameters:\n    fingers: 3\n'
                    'other:\n  ros__parameters:\n    fingers: 9\n')
    assert read_parameter_file(path, 'gp') == {'fingers': 3, 'force_norm': 'linf'}
    bad = tmp_path / 'bad.yaml'
    bad.write_text('- just a list\n')
    with pytest.raises(InvalidParameterError, match='not a ROS 2 parameter file'):
        read_parameter_file(bad)
    with pytest.raises(InvalidParameterError, match='cannot read'):
        read_parameter_file(tmp_path / 'missing.yaml')


# -- the node, the config and the bag tool agree -------------------------------------------

def _boundary_values(spec):
    """Values at and just beyond each rule of *spec*, plus wrong types."""
    if spec.kind is bool:
        return [True, False, 1, 'true']
    if spec.kind is str:
        words = list(spec.choices or ()) + [c.upper() for c in spec.choices or ()]
        return words + ['', 'x', ' map', 'map ', 'builtin:square', 3]
    if spec.kind is tuple:
        return [(), (0.0, 0.0, 1.0, -0.5), (0.0, 0.0, 1.0), (0.0, 0.0, -1.0),
                (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (1.0, math.nan, 0.0, 0.0),
                (0.0, 0.0, math.inf), (0, 0, 1, 0), (0, 0, -1), 1.0]
    low, high = spec.bounds()
    if spec.kind is int:
        return [low - 1, low, low + 1, high - 1, high, high + 1, float(low), True, str(low)]
    values = [-math.inf, math.inf, math.nan, 0.0, -0.0, 5e-324, -1.0, 1]
    if math.isfinite(low):
        values += [low, math.nextafter(low, -math.inf), int(low)]
    if math.isfinite(high):
        # Just above the top: rclpy's own range check lets it through (it allows a relative
        # 1e-6 at the ends), the schema's rule does not.
        values += [high, math.nextafter(high, math.inf), high * (1.0 + 1e-7), int(high)]
    return values + [1.0]


@pytest.fixture(scope='module')
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def _parameter(name, value):
    """Return an rclpy Parameter; an empty tuple is an empty double array, not bytes."""
    if isinstance(value, tuple):
        if not value:
            return Parameter(name, Parameter.Type.DOUBLE_ARRAY, [])
        value = list(value)
    return Parameter(name, value=value)


def _node(context, **overrides):
    return GraspPlannerNode(
        default_config=False, context=context, namespace=unique_namespace('params'),
        parameter_overrides=[_parameter(k, v) for k, v in overrides.items()])


def _node_starts_with(context, name, value):
    try:
        node = _node(context, **{name: value})
    except (GraspPlanningError, ParameterException):
        return False
    node.destroy_node()
    return True


def _node_sets(node, spec, value):
    result = node.set_parameters([_parameter(spec.name, value)])[0]
    if result.successful:
        node.set_parameters([_parameter(spec.name, spec.default)])
    else:
        assert spec.name in result.reason or 'type' in result.reason, result.reason
    return result.successful


def _config_takes(name, value):
    try:
        config_from_parameters({name: value})
    except InvalidParameterError as exc:
        assert name in str(exc)
        return False
    return True


def _typed(spec, value):
    """Whether *value* is of the parameter's ROS type (what the command line can express)."""
    if spec.kind is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if spec.kind is tuple:
        return isinstance(value, tuple) and all(type(v) is float for v in value)
    return type(value) is spec.kind


def _bag_tool_takes(spec, value):
    """Whether ``grasp-planner bag`` takes *value* for the parameter's option."""
    option = '--' + spec.name.replace('_', '-')
    if spec.kind is bool:
        words = [option if value else '--no-' + option[2:]]
    else:
        text = repr(value) if spec.kind is float else \
            ','.join(repr(v) for v in value) if spec.kind is tuple else str(value)
        words = [f'{option}={text}']        # '=' so that '-inf' is read as a value
    try:
        args = bag.build_parser().parse_args(['in', 'out', *words])
    except SystemExit:
        return False
    try:
        config = config_from_options(args)
    except InvalidParameterError as exc:   # a cross-check (fingers, plane): main exits 2
        assert spec.name in str(exc), exc
        return False
    assert getattr(config, spec.field) == spec.validate(value)
    return True


@pytest.mark.parametrize('spec', CONFIG_SPECS, ids=[s.name for s in CONFIG_SPECS])
def test_node_config_and_bag_tool_accept_the_same_values(context, spec, capsys):
    node = _node(context)
    verdicts = {}
    try:
        for value in _boundary_values(spec):
            verdict = {'config': _config_takes(spec.name, value),
                       'node start-up': _node_starts_with(context, spec.name, value)}
            if not spec.read_only:
                verdict['node set_parameters'] = _node_sets(node, spec, value)
            if spec.option and _typed(spec, value):
                verdict['bag tool option'] = _bag_tool_takes(spec, value)
            assert len(set(verdict.values())) == 1, (spec.name, value, verdict)
            verdicts[repr(value)] = verdict['config']
    finally:
        node.destroy_node()
    capsys.readouterr()
    # Not vacuous: every parameter has values on both sides of its rules.
    assert True in verdicts.values() and False in verdicts.values(), verdicts


def test_boundaries_that_used_to_disagree(context):
    """planarity_tolerance and marker_scale: the node's caps now bind the config too."""
    for name, top in (('planarity_tolerance', 0.5), ('marker_scale', 1000.0)):
        assert _config_takes(name, top) and _node_starts_with(context, name, top)
        above = math.nextafter(top, math.inf)
        assert not _config_takes(name, above) and not _node_starts_with(context, name, above)


def test_node_declares_the_schema_descriptors(context):
    node = _node(context)
    try:
        for spec in PARAMETERS:
            got = node.describe_parameter(spec.name)
            want = spec.descriptor()
            assert got.description == want.description and got.read_only == spec.read_only
            assert got.additional_constraints == want.additional_constraints
            assert list(got.integer_range) == list(want.integer_range), spec.name
            assert list(got.floating_point_range) == list(want.floating_point_range), spec.name
    finally:
        node.destroy_node()


def test_bag_tool_options_keep_their_old_names():
    args = bag.build_parser().parse_args(
        ['in', 'out', '--fingers', '2', '--friction', '0.3', '--norm', 'linf',
         '--mesh-frame-id', 'cam', '--no-publish-markers', '--marker-scale', '0.2'])
    config = config_from_options(args, base=default_config())
    assert (config.fingers, config.friction, config.norm, config.mesh_frame_id,
            config.publish_markers, config.marker_scale) == (2, 0.3, 'linf', 'cam', False, 0.2)
    unset = config_from_options(bag.build_parser().parse_args(['in', 'out']), default_config())
    assert unset == default_config()
    assert {s.name for s in PARAMETERS if s.option} == {
        'fingers', 'friction_coefficient', 'force_norm', 'mesh_frame_id', 'max_vertices',
        'planarity_tolerance', 'publish_markers', 'marker_scale', 'cloud_outlier_filter',
        'cloud_outlier_neighbours', 'cloud_outlier_std_ratio', 'criterion', 'min_opening',
        'max_opening', 'max_span', 'support_plane', 'clearance', 'torsional_friction',
        'approach', 'candidates'}
