"""Issue 3 robustness: the fault matrix (vision_hover.testing.perception_faults) against truth.

Over >= 1000 faulted frames at `ci` (9 fault kinds x 5 sequences x 30 frames, each sequence
between clean frames): zero wrong ids, a detection rate per fault, frames without the full
set flagged, and the full set back within two clean frames after every fault.
"""

from __future__ import annotations

import numpy as np
import pytest

from vision_hover.camera.profile import load_profile
from vision_hover.testing import synthetic as syn
from vision_hover.testing.perception_faults import FAULT_KINDS, fault_sequence, run_fault_matrix

BOARD = syn.example_board()
MIN_DETECTION = {"leave_fov": 0.9, "merge": 0.9, "occlusion": 0.9}


@pytest.fixture(scope="module")
def ci_matrix():
    return run_fault_matrix(load_profile("ci"), BOARD, seed=2026, sequences=5, frames_per_sequence=30)


def test_over_a_thousand_faulted_frames_give_zero_wrong_ids(ci_matrix):
    assert sum(s.frames for s in ci_matrix.values()) >= 1000
    assert {k: s.wrong_ids for k, s in ci_matrix.items()} == dict.fromkeys(FAULT_KINDS, 0)


@pytest.mark.parametrize("kind", FAULT_KINDS)
def test_each_fault_keeps_detecting_the_landmarks_it_leaves_intact(ci_matrix, kind):
    s = ci_matrix[kind]
    assert s.detection_rate >= MIN_DETECTION.get(kind, 0.97), s.as_dict()
    assert s.max_err_eligible_px < 2.0, s.as_dict()
    assert s.recovery_frames <= 2, s.as_dict()


def test_faults_that_hide_landmarks_flag_their_frames(ci_matrix):
    for kind in ("leave_fov", "occlusion", "merge"):
        assert ci_matrix[kind].flagged_frames > 0


def test_pelican_matrix_has_no_wrong_ids():
    res = run_fault_matrix(load_profile("pelican"), BOARD, seed=7, sequences=1, frames_per_sequence=16)
    assert all(s.wrong_ids == 0 for s in res.values()), {k: s.as_dict() for k, s in res.items()}
    assert all(s.detection_rate >= 0.85 for s in res.values()), {k: s.as_dict() for k, s in res.items()}


def test_fault_sequences_are_deterministic_for_a_seed():
    prof = load_profile("ci")
    a = [f.image for f in fault_sequence("spurious", prof, BOARD, np.random.default_rng(3), 3)]
    b = [f.image for f in fault_sequence("spurious", prof, BOARD, np.random.default_rng(3), 3)]
    assert all(x is not None and y is not None and np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def test_unknown_fault_kind_is_refused():
    with pytest.raises(ValueError, match="allowed"):
        next(fault_sequence("rain", load_profile("ci"), BOARD, np.random.default_rng(0), 1))
