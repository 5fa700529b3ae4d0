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
Numerical tolerances, all in one place.

Every tolerance is *relative*: it is multiplied by a length scale of the input (the radius of
the centred point set) or used on scale-free quantities (angles, ratios, cosines).  No other
module may hold a literal tolerance.
"""

__all__ = [
    'REL_DUPLICATE',
    'REL_DEGENERATE',
    'ANGLE_TOL',
    'REL_CATEGORY',
    'REL_PLANARITY',
    'REL_EXACT',
    'REL_BOUND_ROUNDING',
]

#: Two points closer than this times the shape radius are the same point.
REL_DUPLICATE = 1e-12

#: Area (as a fraction of radius squared) or volume (of radius cubed) below which a shape
#: is degenerate: collinear in 2-D, coplanar in 3-D.
REL_DEGENERATE = 1e-10

#: Angles (radians) closer than this are equal: parallel lines, 120 degree spacing.
ANGLE_TOL = 1e-7

#: Distances between lines of action, relative to the grasp size, below which the lines are
#: taken as coincident (colinear two-finger grasps, concurrent three-finger grasps).
REL_CATEGORY = 1e-7

#: Out-of-plane distance, relative to the shape radius, allowed for points said to be planar.
REL_PLANARITY = 1e-6

#: Relative agreement demanded of exact optima against the brute-force oracles.
REL_EXACT = 1e-9

#: Quality values (Q1 and the distance of the origin to the force polygon) below this, relative
#: to the force scale, are reported as exactly zero (floating-point noise, not a real margin).
REL_QUALITY_ZERO = 1e-12

#: Optima of the Q2 linear program below this, relative to the moment scale of the grasp
#: (positions normalised to unit size), are reported as exactly zero: the LP solver's own
#: feasibility tolerance is about 1e-9.
REL_LP_ZERO = 1e-9

__all__ += ['REL_QUALITY_ZERO', 'REL_LP_ZERO']

#: Out-of-plane (and off-line) distance allowed per unit of coordinate magnitude for points
#: that arrive as float32 (``geometry_msgs/Point32``): 16 half-ulps of a float32, so that a
#: planar polygon in a tilted plane is not rejected for its rounding alone.
REL_FLOAT32 = 2.0 ** -20

__all__ += ['REL_FLOAT32']

#: Relative slack added to certified upper bounds (and to pruning tests) to absorb
#: floating-point rounding in the closed-form Procrustes values and cap bounds.
REL_BOUND_ROUNDING = 1e-12

#: Slack (on cosines, and radians) by which the band search widens every test that picks
#: directions (unit vectors carry rounding of a few ulps; a wider pick only costs time).
REL_DIRECTION_ROUNDING = 1e-9

__all__ += ['REL_DIRECTION_ROUNDING']

#: Centring removes an input's offset only to rounding: its coordinates carry about this many
#: ulps of their magnitude (offset plus size) as noise, and a hull area within that noise
#: times the shape's size counts as zero (collinear points far from the origin).
OFFSET_ROUNDING_ULPS = 64.0

__all__ += ['OFFSET_ROUNDING_ULPS']

#: A 3 x 2 matrix whose second singular direction, after Gram-Schmidt, is below this
#: fraction of the first is treated as rank 1 when its Procrustes frame is completed (any
#: unit normal then attains the same value).
REL_RANK = 1e-14

__all__ += ['REL_RANK']

#: The pruned enumeration's and band search's sharper (second-order) test prunes with this
#: many times ``REL_BOUND_ROUNDING`` of slack: its closed form (u* of the pair's best frame)
#: carries more rounding than the plain bounds.
SHARP_SLACK_FACTOR = 1e3

#: ... and runs only when the pair matrix's smaller singular value s2 is at least this
#: fraction of the pair value P2: below it u* is dominated by rounding, and the plain bound
#: P2 + r_k is used instead.
REL_SHARP_S2 = 1e-3

__all__ += ['SHARP_SLACK_FACTOR', 'REL_SHARP_S2']

#: Half-width, radians, below which a box of the branch and bound is closed by scoring its
#: candidate triples whatever their number: finer boxes would only resolve rounding.
REL_TINY_BOX = 1e-9

__all__ += ['REL_TINY_BOX']

#: Relative slack on the outlier filter's threshold: a score within this fraction of the
#: threshold is kept, so that equal scores (a regular lattice) that differ by rounding alone
#: are not cut.
REL_OUTLIER_SLACK = 1e-12

__all__ += ['REL_OUTLIER_SLACK']

#: Relative error bound aimed at by the default tessellation of a cylinder or cone primitive
#: (:mod:`.primitives`): the solid's optimum is at most this fraction above that of its
#: regular N-gon polytope, N the smallest multiple of 12 with 1 / cos(pi / N) - 1 below it.
PRIMITIVE_REL_ERROR = 1e-5

__all__ += ['PRIMITIVE_REL_ERROR']

#: Relative slack of the inscribed prism's certified cell bounds
#: (:mod:`.prism.inscribed_bounds`, :mod:`.prism.inscribed_polish`) and of the apex-inside
#: and foot-on-edge tests of :func:`.inscribed.max_contained_side`, relative to the
#: polygon's size: they may only err upwards, and the section computations carry rounding of
#: a few ulps.
REL_INSCRIBED_ROUNDING = 1e-10

__all__ += ['REL_INSCRIBED_ROUNDING']

#: Ranked alternatives (``candidates``) are distinct when their contact sets are at least
#: this fraction of the shape's radius apart (the Hausdorff distance of the two sets,
#: :func:`.hand.contact_distance`): 10 % of the radius, 15 mm on a 30 cm object.
REL_CANDIDATE_SEPARATION = 0.1

#: A hand limit (opening, span, clearance above the support plane) met to within this
#: fraction of the shape's radius is met: the contacts and lengths carry rounding.
REL_LIMIT_ROUNDING = 1e-12

__all__ += ['REL_CANDIDATE_SEPARATION', 'REL_LIMIT_ROUNDING']

#: Relative gap at which the hand-limited prism search (:mod:`.prism.limited`) stops: its
#: prism's outer side is within this fraction of the certified upper bound on the best
#: feasible one (the box bounds are second order near the optimum, so a smaller gap costs
#: boxes roughly as its inverse square root).
REL_LIMITED_GAP = 1e-6

__all__ += ['REL_LIMITED_GAP']

#: Double normals of a polytope (:mod:`.jaw`), relative to the hull's radius: adjacent hull
#: triangles whose far vertices lie this close to each other's planes are one face; support
#: values this close are tied (an edge or a face is antipodal); a foot this far outside an
#: edge or a face is on it.
REL_JAW_TIE = 1e-9

#: ... and two double normals whose contacts agree to this are the same chord.
REL_JAW_SAME = 1e-8

__all__ += ['REL_JAW_TIE', 'REL_JAW_SAME']
