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

"""The choice of the exact searches: choose() on hand-made features, its limits, threads."""

import dataclasses
import math

from grasp_planner_ros.core.prism import boxes
from grasp_planner_ros.core.prism.choice import (band_limit, choose, DEFAULT_TUNING, Features,
                                                 search_threads, Step, Tuning)
import pytest

#: A small tuning with round numbers, so that every expected budget is written out.
T = Tuning(enum_max=100, pruned_predicted=1.0e6, pruned_round_predicted=3.0e6,
           band_work_per_vertex=2000.0, boxes_budget=1.0e8, boxes_budget_per_vertex=5000.0,
           overrun=2.0)


def test_tuning_is_frozen_and_the_default():
    assert DEFAULT_TUNING == Tuning()
    with pytest.raises(dataclasses.FrozenInstanceError):
        DEFAULT_TUNING.enum_max = 3
    assert dataclasses.replace(DEFAULT_TUNING, enum_max=3).enum_max == 3
    assert DEFAULT_TUNING.enum_max == 100


def test_features_default_to_not_measured():
    f = Features(500)
    assert f == (500, None, False, None)
    assert f._replace(band_predicted=7.0).band_predicted == 7.0


@pytest.mark.parametrize('h', [4, 50, 100])
def test_small_hulls_are_enumerated(h):
    # Whatever else was measured, up to enum_max vertices the enumeration alone runs.
    assert choose(Features(h, 1.0, True, 1.0), T) == (Step('enumeration', math.inf),)


def test_nothing_measured_leaves_the_boxes_alone():
    assert choose(Features(101), T) == (Step('boxes', 1.0e8),)


def test_band_first_when_predicted_within_its_limit():
    # 500 vertices: limit 2000 * 500 = 1e6; budget twice the larger of the prediction and
    # the per-vertex work.
    assert choose(Features(500, band_predicted=4.0e5), T) == (
        Step('band', 2.0e6), Step('boxes', 1.0e8))
    assert choose(Features(500, band_predicted=1.0e6), T) == (
        Step('band', 2.0e6), Step('boxes', 1.0e8))
    assert choose(Features(500, band_predicted=1.0e6 + 1.0), T) == (Step('boxes', 1.0e8),)
    assert choose(Features(500, band_predicted=math.inf), T) == (Step('boxes', 1.0e8),)


def test_band_budget_follows_a_prediction_above_the_per_vertex_work():
    # 40000 vertices: the limit grows with sqrt(h / 1e4): 2000 * 40000 * 2 = 1.6e8.
    assert choose(Features(40000, band_predicted=1.5e8), T) == (
        Step('band', 3.0e8), Step('boxes', 2.0e8))
    assert choose(Features(40000, band_predicted=1.7e8), T) == (Step('boxes', 2.0e8),)


def test_band_then_pruned_then_boxes():
    # Both within their limits: the band search first, the pruned enumeration next.
    assert choose(Features(500, pruned_predicted=9.0e5, band_predicted=8.0e5), T) == (
        Step('band', 2.0e6), Step('pruned', 2.0e6), Step('boxes', 1.0e8))


def test_band_must_beat_the_pruned_prediction():
    # band_limit's rival: a band prediction above the pruned enumeration's is not chosen.
    assert choose(Features(500, pruned_predicted=3.0e5, band_predicted=4.0e5), T) == (
        Step('pruned', 2.0e6), Step('boxes', 1.0e8))


def test_pruned_within_its_limit():
    assert choose(Features(500, pruned_predicted=1.0e6), T) == (
        Step('pruned', 2.0e6), Step('boxes', 1.0e8))
    assert choose(Features(500, pruned_predicted=1.0e6 + 1.0), T) == (Step('boxes', 1.0e8),)


def test_round_hulls_have_the_larger_pruned_limit():
    # Between the two limits only a round hull takes it, with the round budget.
    assert choose(Features(500, 2.5e6, True), T) == (
        Step('pruned', 6.0e6), Step('boxes', 1.0e8))
    assert choose(Features(500, 2.5e6, False), T) == (Step('boxes', 1.0e8),)
    assert choose(Features(500, 3.5e6, True), T) == (Step('boxes', 1.0e8),)
    # A round limit below the plain one does not lower it.
    low = dataclasses.replace(T, pruned_round_predicted=1.0e5)
    assert choose(Features(500, 5.0e5, True), low) == (
        Step('pruned', 2.0e6), Step('boxes', 1.0e8))


def test_boxes_last_with_the_larger_budget():
    # max(boxes_budget, boxes_budget_per_vertex h): 1e8 up to 20000 vertices, then 5000 h.
    assert choose(Features(20000), T)[-1] == Step('boxes', 1.0e8)
    assert choose(Features(100000), T)[-1] == Step('boxes', 5.0e8)
    for features in (Features(500, 1.0, True, 1.0), Features(500, 1e12, False, 1e12)):
        steps = choose(features, T)
        assert steps[-1].search == 'boxes' and [s.search for s in steps].count('boxes') == 1


def test_default_choice_uses_the_default_tuning():
    assert choose(Features(100)) == (Step('enumeration', math.inf),)
    assert choose(Features(101)) == (Step('boxes', 1.0e8),)
    assert choose(Features(1000, 1.3e6)) == (Step('pruned', 2.6e6), Step('boxes', 1.0e8))


def test_band_limit():
    assert band_limit(Features(500), T) == 1.0e6
    assert band_limit(Features(10000), T) == 2.0e7
    assert band_limit(Features(40000), T) == 1.6e8
    assert band_limit(Features(500, 3.0e5), T) == 3.0e5        # its rival, which would run
    assert band_limit(Features(500, 2.0e6), T) == 1.0e6        # a rival that would not run
    assert band_limit(Features(500, 2.0e6, True), T) == 1.0e6  # the round rival is lower
    assert band_limit(Features(500, 9.0e5, True), T) == 9.0e5
    assert band_limit(Features(1000)) == 2.0e6                 # the default tuning


def test_band_runs_when_the_pruned_prediction_is_over_its_limit():
    # Neither rival: a pruned prediction above its own limit does not bound the band's.
    assert choose(Features(500, pruned_predicted=5.0e6, band_predicted=9.0e5), T) == (
        Step('band', 2.0e6), Step('boxes', 1.0e8))


def test_search_threads_within_the_spare_bytes():
    # No limit: every search takes them all.
    assert search_threads(2, 1000, 10 ** 6) == {'band': 2, 'pruned': 2, 'boxes': 2}
    assert search_threads(2, 1000, 10 ** 6, math.inf) == {'band': 2, 'pruned': 2, 'boxes': 2}
    # Nothing spare: one thread each, but the band search's few dozen bytes.
    assert search_threads(2, 1000, 10 ** 6, 0) == {'band': 2, 'pruned': 1, 'boxes': 1}
    # The pruned enumeration's 48 h bytes a thread (48000 here), the boxes' thread_bytes.
    assert search_threads(4, 1000, 10 ** 5, 47999) == {'band': 4, 'pruned': 1, 'boxes': 1}
    assert search_threads(4, 1000, 10 ** 5, 48000) == {'band': 4, 'pruned': 2, 'boxes': 1}
    assert search_threads(4, 1000, 10 ** 5, 10 ** 5) == {'band': 4, 'pruned': 3, 'boxes': 2}
    assert search_threads(4, 1000, 10 ** 5, 2.5e5) == {'band': 4, 'pruned': 4, 'boxes': 3}
    # Never more than asked for.
    assert search_threads(2, 1000, 10 ** 5, 1e12) == {'band': 2, 'pruned': 2, 'boxes': 2}
    assert search_threads(1, 1000, 10 ** 5, 1e12) == {'band': 1, 'pruned': 1, 'boxes': 1}


def test_search_threads_with_the_boxes_work_space():
    # As the solver asks: 1000 vertices on a sphere are 24000 bytes, less than a second
    # thread of the boxes needs, more than the pruned enumeration's.
    assert boxes.thread_bytes(1000) > 24000 > 48 * 300
    assert search_threads(2, 1000, boxes.thread_bytes(1000), 24000) == {
        'band': 2, 'pruned': 1, 'boxes': 1}
    assert search_threads(2, 300, boxes.thread_bytes(300), 10 ** 7) == {
        'band': 2, 'pruned': 2, 'boxes': 2}
