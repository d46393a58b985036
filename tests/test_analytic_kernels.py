"""The compiled masks of the analytic camera (world/analytic_kernels.py) against their numpy
references: AnalyticCamera.visible, hidden_landmarks and VehicleShape.hides, on random poses and
mountings where disks cross the image border, go behind the camera and behind the vehicle."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vision_hover.camera.gimbal import R_BC
from vision_hover.camera.profile import load_profile
from vision_hover.testing import synthetic as syn
from vision_hover.world import analytic_kernels as ak
from vision_hover.world.analytic_camera import AnalyticCamera, disk_samples_W, hidden_landmarks
from vision_hover.world.vehicle import vehicle_shape


def test_hides_equals_the_numpy_reference_on_random_points():
    v = vehicle_shape()
    arrays = ak.VehicleArrays.of(v)
    rng = np.random.default_rng(3)
    hits = 0
    for _ in range(50):
        R = Rotation.random(random_state=rng).as_matrix()
        r_C = rng.normal(size=(400, 3)) * rng.choice([0.02, 0.2, 2.0], size=(400, 1))
        r_C[:5] = [[0.0, 0.0, 1.0], [1e-9, 0.0, 1.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
        ref = v.hides(r_C, R)
        assert np.array_equal(ak.hides(r_C, R, arrays), ref)
        hits += int(ref.sum())
    assert hits > 500  # the points do meet the vehicle, often


def test_union_cone_holds_every_narrow_cone_and_is_used():
    """A ray the union cone leaves out lies outside each member's bounding cone by more than the kernel's
    1e-9 (so skipping the members changes no mask); for the vehicle the union is narrower than a hemisphere
    around the rotors' side, so rays towards the ground skip its 13 narrow primitives."""
    arrays = ak.VehicleArrays.of(vehicle_shape())
    axis, cos_union = arrays.cone_union[:3], arrays.cone_union[3]
    members = (arrays.cone_rad >= ak.UNION_MIN_RAD) & (arrays.cone_rad <= ak.UNION_MAX_RAD)
    assert members.sum() == len(members) - 1 and cos_union > -1.0
    u = np.random.default_rng(5).normal(size=(200000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    out = u[u @ axis < cos_union]
    assert len(out) > 50000
    margin = arrays.cone_cos[members] - out @ arrays.cone_dir[members].T  # cos(radius) - cos(angle to the axis)
    assert margin.min() > 1e-6
    spread = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    assert ak.union_cone(spread, np.full(3, 1.57))[3] == -2.0  # wider than pi - 0.01: never skips
    assert ak.union_cone(spread[[0, 2]], np.full(2, 0.1))[3] == -2.0  # opposite cones: no axis


@pytest.mark.parametrize("name", ["ci", "pelican"])
def test_frame_masks_equal_visible_and_hidden_landmarks(name):
    prof = load_profile(name)
    board = syn.example_board()
    vehicle = vehicle_shape()
    cam = AnalyticCamera(prof, board, np.random.default_rng(0), vehicle=vehicle)
    samples = disk_samples_W(board, 32)
    rng = np.random.default_rng(11)
    seen: dict[str, set[Any]] = {"visible": set(), "hidden": set()}
    for trial in range(300):
        p_WC = np.array([*rng.normal(0.0, 0.4, 2), rng.uniform(0.05, 3.0)])
        if trial % 3 == 0:  # a random view: disks behind the camera, across the border
            R_WC = Rotation.random(random_state=rng).as_matrix()
        else:  # looking down near the board, the border cutting some disks
            R_WC = R_BC(0.0, 0.0) @ Rotation.from_rotvec(rng.normal(0.0, 0.5, 3)).as_matrix()
        R_bc = R_BC(*rng.uniform(-1.5, 1.5, 2)) if trial % 2 else Rotation.random(random_state=rng).as_matrix()
        visible, hidden = ak.masks(cam._rings, samples, p_WC, R_WC, R_bc, cam._lens, cam.margin_px,
                                   ak.VehicleArrays.of(vehicle), shared=trial % 2 == 0)
        ref_hidden = hidden_landmarks(prof, samples, vehicle, R_WC, p_WC, R_bc)
        assert np.array_equal(visible, cam.visible(p_WC, R_WC)), trial
        assert np.array_equal(hidden, ref_hidden), trial
        seen["visible"] |= set(visible.tolist())
        seen["hidden"] |= set(hidden.tolist())
        _, none_hidden = ak.masks(cam._rings, samples, p_WC, R_WC, R_bc, cam._lens, cam.margin_px,
                                  ak.VehicleArrays.none())
        assert not none_hidden.any()
    assert seen == {"visible": {True, False}, "hidden": {True, False}}


def test_observe_uses_the_masks_of_the_references():
    prof = load_profile("ci")
    board = syn.example_board()
    vehicle = vehicle_shape()
    cam = AnalyticCamera(prof, board, np.random.default_rng(0), vehicle=vehicle)
    p_WC, R_WC = np.array([0.05, -0.02, 1.0]), R_BC(0.0, 0.0)
    R_bc = R_BC(0.3, -0.2)
    obs = cam.observe(0.0, p_WC, R_WC, R_bc)
    ref_hidden = hidden_landmarks(prof, cam._samples, vehicle, R_WC, p_WC, R_bc)
    assert cam.last_hidden is not None and np.array_equal(cam.last_hidden, ref_hidden)
    assert np.array_equal(obs.valid, cam.visible(p_WC, R_WC) & ~ref_hidden)
