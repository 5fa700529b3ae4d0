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
The node's parameters, each declared once, and everything derived from them.

Every entry of :data:`PARAMETERS` gives a parameter's name, type, default, range or allowed
values, description with units, read-only flag and the :class:`PlannerConfig` field it sets
(in the spirit of generate_parameter_library).  From that one table come

- the node's ``ParameterDescriptor`` s (:meth:`ParameterSpec.descriptor`) and its on-set
  validation (:func:`config_from_parameters`);
- :class:`PlannerConfig`: its fields, defaults and validation;
- the bag tool's options (:func:`add_parameter_options`, :func:`config_from_options`);
- the check of ``config/grasp_planner.yaml`` (``test/test_params.py``).

So the node, the bag tool and :class:`PlannerConfig` accept and reject the same values.  The
rules for fingers, friction and norm are the core's (:mod:`grasp_planner_ros.core.validation`),
and those of the hand options (``min_opening`` ... ``candidates``, issue 15) are the core's
:func:`~grasp_planner_ros.core.hand.check_hand`, called on each value alone and then on the
whole config (:func:`hand_options`), so that every combination plan_grasp refuses is refused
at start-up and on a parameter change.

A ``double[]`` parameter (kind ``tuple``: ``support_plane``, ``approach``) is a tuple of
floats in :class:`PlannerConfig`; on the bag tool's command line it is written
``--support-plane=0,0,1,0`` (commas or spaces, brackets optional; ``''`` is empty).

Values are checked as ROS parameters are: a double parameter takes ``1.0``, not ``1``
(rclpy refuses an integer for a double).  Only :class:`PlannerConfig`, a Python object,
also takes an int for a float field.
"""

import argparse
from dataclasses import dataclass, field, make_dataclass, replace
import math
import numbers
import os
import sys
from typing import Callable, Optional

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType)

from ..core.errors import InvalidParameterError
from ..core.hand import check_hand
from ..core.outliers import DEFAULT_NEIGHBOURS, DEFAULT_STD_RATIO
from ..core.tolerances import REL_PLANARITY
from ..core.validation import (check_criterion, check_fingers, check_friction,
                               check_neighbours, check_norm, check_std_ratio, CRITERIA,
                               FINGER_COUNTS, MAX_NEIGHBOURS, MIN_FRICTION, NORMS)

__all__ = [
    'PACKAGE_NAME',
    'ParameterSpec',
    'PARAMETERS',
    'INPUT_RELIABILITIES',
    'SCHEMA',
    'PARAMETER_FIELDS',
    'PlannerConfig',
    'config_from_parameters',
    'parameters_from_config',
    'default_config',
    'find_default_config',
    'read_parameter_file',
    'add_parameter_options',
    'config_from_options',
    'parameter_table',
    'hand_options',
    'MAX_CANDIDATES',
]

PACKAGE_NAME = 'grasp_planner_ros'

_ROS_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
              float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING,
              tuple: ParameterType.PARAMETER_DOUBLE_ARRAY}
#: Values of ``input_reliability``.
INPUT_RELIABILITIES = ('reliable', 'best_effort')

_TYPE_WORDS = {bool: 'true or false', int: 'an integer', float: 'a floating-point number',
               str: 'a string', tuple: 'a list of floating-point numbers'}

#: Largest ``candidates``: the poses of one grasp_candidates PoseArray.
MAX_CANDIDATES = 1000


@dataclass(frozen=True)
class ParameterSpec:
    """
    One node parameter: its declaration, and the rules every consumer derives from it.

    Attributes
    ----------
    name : str
        ROS parameter name.
    kind : {bool, int, float, str, tuple}
        Parameter type (float is a ROS double, tuple a ROS double array).
    default : object
        Built-in default (``config/grasp_planner.yaml`` must repeat it).
    description : str
        What it does, with units.
    field : str or None
        The :class:`PlannerConfig` field it sets; None for a node-only parameter.
    minimum, maximum : number or None
        Inclusive range; None is unbounded.  Integers need both.
    choices : tuple or None
        Allowed values (after *rule* normalised the value).
    rule : callable or None
        Extra check returning the normalised value or raising
        :class:`InvalidParameterError`; its words go to *rule_text*.
    rule_text : str
        The extra rule in words, for the descriptor's ``additional_constraints``.
    read_only : bool
        Set at start-up only.
    option : bool
        Also an option of the bag tool (it plans offline, so not the queue depths).
    aliases : tuple of str
        Further option names of the bag tool (kept from earlier releases).
    metavar : str or None
        Option value name in the bag tool's help.

    """

    name: str
    kind: type
    default: object
    description: str
    field: Optional[str] = None
    minimum: Optional[float] = None
    maximum: Optional[float] = None
    choices: Optional[tuple] = None
    rule: Optional[Callable[[object], object]] = None
    rule_text: str = ''
    read_only: bool = False
    option: bool = False
    aliases: tuple = ()
    metavar: Optional[str] = None

    def validate(self, value, exact=True):
        """
        Return *value* normalised, or raise if it breaks this parameter's rule.

        *exact* requires the ROS type itself (a float for a double); otherwise any real
        number is taken for a float.

        Raises
        ------
        InvalidParameterError
            Naming the parameter, the value and the rule.

        """
        value = self._typed(value, exact)
        if self.rule is not None:
            try:
                value = self.rule(value)
            except InvalidParameterError as exc:
                raise self._rejected(value, str(exc)) from None
        if self.choices is not None and value not in self.choices:
            raise self._rejected(value, f'must be one of {self._choice_words()}')
        if self.kind in (int, float):
            low, high = self.bounds()
            if math.isnan(value):
                raise self._rejected(value, 'must be a number, not NaN')
            if not low <= value <= high:
                raise self._rejected(value, f'must be {self._range_words()}')
        return value

    def _typed(self, value, exact):
        kind = self.kind
        if kind is tuple:
            return self._typed_array(value, exact)
        if kind is float and not exact:
            ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
        elif kind is int:
            ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
        else:
            ok = isinstance(value, kind)
        if not ok:
            hint = ''
            if kind is float and isinstance(value, int) and not isinstance(value, bool):
                hint = f' (write {value}.0, not {value})'
            raise self._rejected(value, f'must be {_TYPE_WORDS[kind]}{hint}')
        return kind(value)

    def _typed_array(self, value, exact):
        """Return a double array *value* as a tuple of floats (ints too unless *exact*)."""
        def number(x):
            if exact:
                return isinstance(x, float)
            return isinstance(x, numbers.Real) and not isinstance(x, bool)
        if isinstance(value, (str, bytes)) or not hasattr(value, '__iter__') \
                or not all(number(x) for x in value):
            hint = ' (write 1.0, not 1)' if exact and hasattr(value, '__iter__') \
                and not isinstance(value, (str, bytes)) \
                and all(isinstance(x, numbers.Integral) for x in value) else ''
            raise self._rejected(value, f'must be {_TYPE_WORDS[tuple]}{hint}')
        return tuple(float(x) for x in value)

    def _rejected(self, value, reason):
        return InvalidParameterError(f'parameter {self.name}={value!r} rejected: {reason}')

    def _choice_words(self):
        return ', '.join(repr(c) for c in self.choices)

    def _range_words(self):
        low, high = (None if b is None else f'{b:g}' if isinstance(b, float) else str(b)
                     for b in (self.minimum, self.maximum))
        if low is not None and high is not None:
            return f'from {low} to {high}'
        if low is None and high is None:
            return 'any number'
        return f'>= {low}' if low is not None else f'<= {high}'

    def constraints(self):
        """Return the rules in words (the descriptor's ``additional_constraints``)."""
        words = []
        if self.choices is not None:
            words.append(f'one of {self._choice_words()}')
        if self.minimum is not None or self.maximum is not None:
            words.append(self._range_words())
        if self.rule_text:
            words.append(self.rule_text)
        return '; '.join(words)

    def bounds(self):
        """Return the inclusive (low, high) range of a number, from choices if given."""
        if self.choices is not None and self.kind is int:
            return min(self.choices), max(self.choices)
        low = -math.inf if self.minimum is None else self.minimum
        high = math.inf if self.maximum is None else self.maximum
        return low, high

    def descriptor(self):
        """Return the ``rcl_interfaces/ParameterDescriptor`` the node declares."""
        desc = ParameterDescriptor(
            name=self.name, type=_ROS_TYPES[self.kind], description=self.description,
            additional_constraints=self.constraints(), read_only=self.read_only)
        if self.kind is int:
            low, high = self.bounds()
            desc.integer_range = [IntegerRange(from_value=low, to_value=high, step=1)]
        elif self.kind is float and (self.minimum is not None or self.maximum is not None):
            low, high = self.bounds()
            desc.floating_point_range = [FloatingPointRange(from_value=float(low),
                                                            to_value=float(high), step=0.0)]
        return desc

    def parse(self, text):
        """Return the command-line *text* as a valid value, or raise ArgumentTypeError."""
        try:
            value = _array_text(text) if self.kind is tuple else self.kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f'{self.name} must be {_TYPE_WORDS[self.kind]}, got {text!r}') from None
        try:
            return self.validate(value)
        except InvalidParameterError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    def add_option(self, parser):
        """Add this parameter's option (default None: keep the node's value) to *parser*."""
        names = ['--' + self.name.replace('_', '-'), *self.aliases]
        help_text = f"{self.description} (default: the node's {self.name})"
        if self.kind is bool:
            parser.add_argument(*names, dest=self.name, default=None, help=help_text,
                                action=argparse.BooleanOptionalAction)
            return
        metavar = self.metavar
        if metavar is None and self.choices is not None:
            metavar = '{' + ','.join(str(c) for c in self.choices) + '}'
        parser.add_argument(*names, dest=self.name, default=None, type=self.parse,
                            metavar=metavar, help=help_text)


def _array_text(text):
    """Return the command-line text of a double array (``0,0,1,0``, ``[0 0 1 0]``) as a tuple."""
    words = text.strip().strip('[]()').replace(',', ' ').split()
    return tuple(float(w) for w in words)


#: Each hand option checked alone by :func:`check_hand`, in a context where it is allowed:
#: option -> (fingers, other options).
_HAND_CONTEXT = {
    'min_opening': (2, {}), 'max_opening': (2, {}), 'max_span': (3, {}),
    'support_plane': (3, {}), 'clearance': (3, {'support_plane': (0.0, 0.0, 1.0, 0.0)}),
    'torsional_friction': (2, {}), 'approach': (2, {}), 'candidates': (3, {}),
}


def _hand_rule(name):
    """Return the schema rule of hand option *name*: the core's check_hand on it alone."""
    fingers, others = _HAND_CONTEXT[name]

    def rule(value):
        check_hand(3, fingers, **others, **_hand_kwargs({name: value}))
        return value
    rule.__doc__ = f'Check {name} alone with grasp_planner_ros.core.hand.check_hand.'
    return rule


def _hand_kwargs(values):
    """Map the node's "no limit" values (0, inf, empty) to plan_grasp's None."""
    out = dict(values)
    for name, none in (('min_opening', 0.0), ('max_opening', math.inf),
                       ('max_span', math.inf), ('support_plane', ())):
        if name in out and out[name] == none:
            out[name] = None
    return out


#: PlannerConfig fields of the hand options, in plan_grasp's keyword names.
_HAND_FIELDS = ('min_opening', 'max_opening', 'max_span', 'support_plane', 'clearance',
                'torsional_friction', 'approach', 'candidates')


def hand_options(config):
    """
    Return the hand keywords of :func:`~grasp_planner_ros.plan_grasp` for *config*.

    No-limit values become None (``min_opening`` 0, ``max_opening`` and ``max_span`` inf,
    an empty ``support_plane``); ``support_plane`` (a b c d, in the input's header frame)
    and ``approach`` are tuples of floats.
    """
    return _hand_kwargs({name: getattr(config, name) for name in _HAND_FIELDS})


def _check_frame_id(frame):
    if not frame.strip() or frame != frame.strip():
        raise InvalidParameterError('must be a non-empty frame name without surrounding spaces')
    return frame


#: The node's parameters, in declaration order.
PARAMETERS = (
    ParameterSpec(
        'fingers', int, 3, field='fingers', choices=FINGER_COUNTS, rule=check_fingers,
        option=True,
        description='Number of fingers: 2 (the maximum chord of a planar shape; of a solid, '
                    'a parallel jaw: the longest double normal) or 3 (equilateral triangle or '
                    'prism, by criterion).'),
    ParameterSpec(
        'friction_coefficient', float, 0.5, field='friction', minimum=MIN_FRICTION,
        rule=check_friction, rule_text='finite', option=True, aliases=('--friction',),
        metavar='MU',
        description='Coulomb friction coefficient mu at the contacts (dimensionless).'),
    ParameterSpec(
        'force_norm', str, 'l1', field='norm', choices=NORMS, rule=check_norm,
        rule_text='case-insensitive', option=True, aliases=('--norm',),
        description="Finger-force norm of Q1, Q2 and q_inplane: 'l1' (sum of normal "
                    "forces) or 'linf' (largest normal force)."),
    ParameterSpec(
        'criterion', str, 'circumscribed', field='criterion', choices=CRITERIA,
        rule=check_criterion, rule_text="case-insensitive; 'inscribed' needs fingers 3",
        option=True,
        description="Optimality criterion: 'circumscribed' (Criterion 1: maximum chord, "
                    "circumscribing equilateral triangle or prism) or 'inscribed' (section "
                    '5.1, three fingers: largest inscribed equilateral triangle or prism, '
                    'best against moments within the grip plane).'),
    ParameterSpec(
        'min_opening', float, 0.0, field='min_opening', rule=_hand_rule('min_opening'),
        rule_text='finite, >= 0, <= max_opening; fingers 2 only', option=True,
        metavar='METRES',
        description='Smallest jaw opening of a two-finger grasp: the chord between the '
                    'contacts, input units (metres); 0.0 = no limit.'),
    ParameterSpec(
        'max_opening', float, math.inf, field='max_opening', rule=_hand_rule('max_opening'),
        rule_text='>= 0, >= min_opening; fingers 2 only', option=True, metavar='METRES',
        description='Largest jaw opening of a two-finger grasp, input units (metres); '
                    '.inf = no limit.'),
    ParameterSpec(
        'max_span', float, math.inf, field='max_span', rule=_hand_rule('max_span'),
        rule_text='> 0; fingers 3 only', option=True, metavar='METRES',
        description='Longest distance between two fingertips of a three-finger hand: it '
                    "bounds the contact triangle's longest side, input units (metres); "
                    '.inf = no limit.'),
    ParameterSpec(
        'support_plane', tuple, (), field='support_plane', rule=_hand_rule('support_plane'),
        rule_text='empty or 4 finite numbers, (a, b, c) not zero', option=True,
        metavar='A,B,C,D',
        description='Plane a x + b y + c z + d = 0 the object stands on, in the frame of '
                    "the input message's header (shape_msgs/Plane's convention), the object "
                    'on its positive side; every contact lies clearance above it. '
                    '[] = no plane.'),
    ParameterSpec(
        'clearance', float, 0.0, field='clearance', rule=_hand_rule('clearance'),
        rule_text='finite, >= 0; needs a support_plane when > 0', option=True,
        metavar='METRES',
        description='Distance every contact keeps above support_plane, input units '
                    '(metres).'),
    ParameterSpec(
        'torsional_friction', float, 0.0, field='torsional_friction',
        rule=_hand_rule('torsional_friction'), rule_text='finite, >= 0', option=True,
        metavar='METRES',
        description='Soft-finger torsional friction coefficient of a parallel-jaw grasp of a '
                    'solid: the torque a contact resists about its normal is at most this '
                    'times its normal force, input units of length (metres).'),
    ParameterSpec(
        'approach', tuple, (0.0, 0.0, -1.0), field='approach', rule=_hand_rule('approach'),
        rule_text='3 finite numbers, not all zero', option=True, metavar='X,Y,Z',
        description='Preferred direction the hand moves in to reach the object, input '
                    'header frame (parallel-jaw grasps of solids); [0, 0, -1] = top-down.'),
    ParameterSpec(
        'candidates', int, 1, field='candidates', minimum=1, maximum=MAX_CANDIDATES,
        rule=_hand_rule('candidates'), option=True, metavar='K',
        description='Number of ranked distinct grasps published on grasp_candidates, best '
                    'first (1: the optimum only).'),
    ParameterSpec(
        'mesh_frame_id', str, 'base_link', field='mesh_frame_id', rule=_check_frame_id,
        rule_text='non-empty, no surrounding spaces', option=True, metavar='FRAME',
        description='Frame id stamped on results for shape_msgs/Mesh and '
                    'shape_msgs/SolidPrimitive inputs, which have no header.'),
    ParameterSpec(
        'mesh_file', str, '', field='mesh_file',
        description="Mesh or shape file (or 'builtin:NAME') planned by ~/plan and on "
                    "parameter changes instead of the latest message; '' = none. Units "
                    "are the file's (metres expected)."),
    ParameterSpec(
        'max_vertices', int, 200000, field='max_vertices', minimum=3, maximum=100000000,
        option=True, metavar='N',
        description='Inputs with more vertices (polygon points, mesh vertices, cloud '
                    'points) are '
                    'rejected with a warning.'),
    ParameterSpec(
        'planarity_tolerance', float, REL_PLANARITY, field='planarity_tolerance',
        minimum=0.0, maximum=0.5, option=True, metavar='TOL',
        description='Out-of-plane distance allowed for polygon points, relative to the '
                    'polygon radius (dimensionless; float32 rounding is always allowed).'),
    ParameterSpec(
        'cloud_outlier_filter', bool, True, field='cloud_outlier_filter', option=True,
        description='Remove statistical outliers (flying pixels) from object_cloud points '
                    'before planning: a point goes when its mean distance to its '
                    'cloud_outlier_neighbours nearest points exceeds the mean of those '
                    'distances by cloud_outlier_std_ratio standard deviations.'),
    ParameterSpec(
        'cloud_outlier_neighbours', int, DEFAULT_NEIGHBOURS, field='cloud_outlier_neighbours',
        minimum=1, maximum=MAX_NEIGHBOURS, rule=check_neighbours, option=True, metavar='K',
        description='Neighbours of the outlier filter (points).'),
    ParameterSpec(
        'cloud_outlier_std_ratio', float, DEFAULT_STD_RATIO, field='cloud_outlier_std_ratio',
        rule=check_std_ratio, rule_text='finite, > 0', option=True, metavar='RATIO',
        description='Standard-deviation ratio of the outlier filter (dimensionless); '
                    'smaller removes more.'),
    ParameterSpec(
        'publish_markers', bool, True, field='publish_markers', option=True,
        description='Publish RViz markers on grasp_markers (in a bag: write them).'),
    ParameterSpec(
        'marker_scale', float, 0.0, field='marker_scale', minimum=0.0, maximum=1000.0,
        option=True, metavar='METRES',
        description='Marker size in metres (input units); 0 sizes them from the grasp.'),
    ParameterSpec(
        'input_reliability', str, 'reliable', field='input_reliability',
        choices=INPUT_RELIABILITIES, read_only=True,
        description="QoS reliability of the input subscriptions: 'reliable' matches "
                    "reliable publishers only; 'best_effort' matches both kinds (use it "
                    'for sensor-data publishers, which are best effort).'),
    ParameterSpec(
        'input_queue_depth', int, 10, field='input_queue_depth', minimum=1, maximum=1000,
        read_only=True,
        description='Depth of the keep-last input subscriptions (messages).'),
    ParameterSpec(
        'output_queue_depth', int, 1, field='output_queue_depth', minimum=1, maximum=1000,
        read_only=True,
        description='Depth of the latched outputs (messages): 1 latches the latest grasp; '
                    'raise it so subscribers of a fast stream miss none.'),
    ParameterSpec(
        'default_config_file', str, '', read_only=True,
        description="Parameter file whose values are this node's defaults (found in the "
                    "package share directory or source checkout; '' = built-in defaults). "
                    'Override with -p to read another file.'),
)

#: Parameter name -> its :class:`ParameterSpec`.
SCHEMA = {spec.name: spec for spec in PARAMETERS}

#: ROS parameter name -> :class:`PlannerConfig` field.
PARAMETER_FIELDS = {spec.name: spec.field for spec in PARAMETERS if spec.field}


def _validate_config(config):
    """``PlannerConfig.__post_init__``: validate and normalise every field."""
    for spec in PARAMETERS:
        if spec.field:
            value = spec.validate(getattr(config, spec.field), exact=False)
            object.__setattr__(config, spec.field, value)
    try:
        check_criterion(config.criterion, config.fingers)
    except InvalidParameterError as exc:
        raise SCHEMA['criterion']._rejected(config.criterion, str(exc)) from None
    try:
        # The planner's own check of the hand options with fingers and criterion (the
        # plane is the node's four numbers: a 3-D check).
        check_hand(3, config.fingers, criterion=config.criterion, **hand_options(config))
    except InvalidParameterError as exc:
        raise InvalidParameterError(f'hand parameters rejected: {exc}') from None


def _config_docstring():
    lines = ['Immutable planner settings, one field per node parameter (validated on creation).',
             '', 'Attributes', '----------']
    for spec in PARAMETERS:
        if spec.field:
            lines += [f'{spec.field} : {spec.kind.__name__}',
                      f'    Parameter ``{spec.name}``: {spec.description}']
    lines += ['', 'Raises', '------', 'InvalidParameterError',
              '    On construction (also through :func:`dataclasses.replace`) when a value '
              'breaks its rule; the message names the parameter.']
    return '\n'.join(lines)


def _config_class():
    """Build :class:`PlannerConfig` from the schema: a frozen dataclass, one field each."""
    cls = make_dataclass(
        'PlannerConfig',
        [(s.field, s.kind, field(default=s.default)) for s in PARAMETERS if s.field],
        frozen=True,
        namespace={'__post_init__': _validate_config, '__doc__': _config_docstring()})
    cls.__module__ = __name__
    return cls


#: Immutable planner settings, generated from :data:`PARAMETERS` (see its docstring).
PlannerConfig = _config_class()


def config_from_parameters(values, base=None):
    """
    Return *base* (default: ``PlannerConfig()``) with ROS parameter values applied.

    Parameters
    ----------
    values : mapping of str to value
        ROS parameter names and values of their ROS types; names not in :data:`SCHEMA`
        (``use_sim_time``, ...) are ignored, node-only ones only validated.
    base : PlannerConfig, optional
        Config whose other fields are kept.

    Raises
    ------
    InvalidParameterError
        If a value breaks its rule; the message names the parameter, value and rule.

    """
    config = PlannerConfig() if base is None else base
    changes = {}
    for name, value in values.items():
        spec = SCHEMA.get(name)
        if spec is None:
            continue
        value = spec.validate(value)
        if spec.field:
            changes[spec.field] = value
    return replace(config, **changes) if changes else config


def parameters_from_config(config):
    """
    Return the ROS parameter values of *config* as a dict (inverse of the above).

    A double array is a list, as rclpy and a parameter file give it.
    """
    return {name: list(value) if isinstance(value, tuple) else value
            for name, value in ((n, getattr(config, a)) for n, a in PARAMETER_FIELDS.items())}


def default_config():
    """
    Return the config the node starts with when given no parameters.

    That is the schema's defaults overridden by the package's ``config/grasp_planner.yaml``
    when :func:`find_default_config` finds it, as the node does.
    """
    path = find_default_config()
    if path is None:
        return PlannerConfig()
    return config_from_parameters(read_parameter_file(path))


def find_default_config():
    """
    Return the path of the default ``config/grasp_planner.yaml``, or None if not found.

    Looked up, in order: the package's share directory in the ament index (a colcon or ROS
    install), ``<sys.prefix>/share/grasp_planner_ros`` (``pip install .``), and the source
    checkout holding this package (``pip install -e .``).
    """
    name = os.path.join('config', 'grasp_planner.yaml')
    candidates = []
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(os.path.join(get_package_share_directory(PACKAGE_NAME), name))
    except (ImportError, LookupError, OSError, ValueError):
        pass  # no ament index (pip install): fall through to the other places
    candidates.append(os.path.join(sys.prefix, 'share', PACKAGE_NAME, name))
    checkout = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    candidates.append(os.path.join(checkout, name))
    for path in candidates:
        if os.path.isfile(path):
            return path
    return None


def read_parameter_file(path, node_name='grasp_planner'):
    """
    Return the ``ros__parameters`` of a ROS 2 parameter file for *node_name* as a dict.

    Entries for ``/**``, ``/**/node_name``, ``node_name`` and ``/node_name`` are merged in
    that order (later, more specific ones win).  Values are not validated here.

    Raises
    ------
    InvalidParameterError
        Unreadable file or not a ROS 2 parameter file.

    """
    import yaml
    try:
        with open(path, encoding='utf-8') as stream:
            data = yaml.safe_load(stream)
    except (OSError, yaml.YAMLError) as exc:
        raise InvalidParameterError(f'{path}: cannot read parameter file: {exc}') from None
    if not isinstance(data, dict):
        raise InvalidParameterError(f'{path}: not a ROS 2 parameter file')
    merged = {}
    for key in ('/**', f'/**/{node_name}', node_name, f'/{node_name}'):
        entry = data.get(key)
        if isinstance(entry, dict) and isinstance(entry.get('ros__parameters'), dict):
            merged.update(entry['ros__parameters'])
    return merged


def add_parameter_options(parser):
    """Add an option per bag-tool parameter of :data:`PARAMETERS` to *parser*."""
    group = parser.add_argument_group(
        'planner parameters', "the node's parameters; unset ones keep the node's defaults "
        '(PlannerConfig, then config/grasp_planner.yaml, then --params-file)')
    for spec in PARAMETERS:
        if spec.option:
            spec.add_option(group)
    return group


def config_from_options(args, base=None):
    """Return *base* with the parameter options given in *args* (argparse namespace)."""
    values = {spec.name: getattr(args, spec.name) for spec in PARAMETERS
              if spec.option and getattr(args, spec.name, None) is not None}
    return config_from_parameters(values, base)


def _range_text(spec):
    """Return a parameter's rule in words: its choices, range and extra rule."""
    parts = []
    if spec.choices is not None:
        parts.append(' or '.join(f'`{c}`' for c in spec.choices))
    if spec.minimum is not None and spec.maximum is not None:
        parts.append(f'{spec.minimum:g} to {spec.maximum:g}')
    elif spec.minimum is not None:
        parts.append(f'>= {spec.minimum:g}')
    if spec.rule_text:
        parts.append(spec.rule_text)
    return '; '.join(parts) or 'any'


def _array_words(values):
    return '[' + ', '.join(f'{v:g}' for v in values) + ']'


def parameter_table():
    """Return the Markdown table of every parameter (docs/node.md holds it verbatim)."""
    rows = ['| parameter | type | default | rule | read-only | description |',
            '|---|---|---|---|---|---|']
    for spec in PARAMETERS:
        default = repr(spec.default) if spec.kind is str else str(spec.default).lower() \
            if spec.kind is bool else _array_words(spec.default) if spec.kind is tuple \
            else f'{spec.default:g}'
        kind = 'double[]' if spec.kind is tuple else spec.kind.__name__
        rows.append(f'| `{spec.name}` | {kind} | `{default}` | '
                    f'{_range_text(spec)} | {"yes" if spec.read_only else "no"} | '
                    f'{spec.description} |')
    return '\n'.join(rows) + '\n'
