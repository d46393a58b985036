"""What the camera sees of its vehicle (issue 12, section 6): the URDF's visuals as PyBullet draws
them, the occluder model read from the same file, and the renderers and metrics that use it."""

from __future__ import annotations

from typing import cast

import numpy as np
import pybullet as pb
import pytest

from vision_hover.episode.vision import _System, make_renderer
from vision_hover.runner import prepare_scenario
from vision_hover.scenarios.vision import VisionScenario
from vision_hover.world.analytic_camera import AnalyticCamera, disk_samples_W, hidden_landmarks
from vision_hover.world.pybullet_plant import PyBulletPlant
from vision_hover.world.vehicle import read_vehicle_shape, vehicle_shape


def _system(*sets: str) -> _System:
    cfg = cast(VisionScenario, prepare_scenario("hover", ["camera.profile=ci", "camera.noise.read_sigma=0", *sets])
               .config)
    return _System(cfg)


def _pose(s: _System):
    p_WC, R_WC = s.plant.camera_pose()
    return p_WC, R_WC, s.plant.state().R_WB.T @ R_WC


def _pybullet_hits(v, directions: np.ndarray, grow: float) -> np.ndarray:
    """Independent reference: the model's boxes and cylinders, grown by ``grow`` [m] in every
    extent, as PyBullet collision shapes hit by pb.rayTestBatch from the camera centre (1 m)."""
    from scipy.spatial.transform import Rotation

    c = pb.connect(pb.DIRECT)
    try:
        for prim in v.primitives:
            q = list(Rotation.from_matrix(prim.R_BL).as_quat())  # scalar-last, as PyBullet
            half = prim.half + grow
            if prim.kind == "box":
                shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=list(half), physicsClientId=c)
            else:
                shape = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=half[0], height=2 * half[2],
                                                physicsClientId=c)
            pb.createMultiBody(0.0, shape, -1, list(prim.centre_B), q, physicsClientId=c)
        ends = (v.camera_B + directions).tolist()
        hits = pb.rayTestBatch([list(v.camera_B)] * len(directions), ends, physicsClientId=c)
    finally:
        pb.disconnect(c)
    return np.array([h[0] >= 0 for h in hits])


def test_segment_test_agrees_with_pybullet_ray_casts():
    """4000 random rays from the camera centre: every ray PyBullet finds on the model shrunk by
    1 mm we find, and every ray we find PyBullet finds on the model grown by 1 mm (Bullet's convex
    ray casts carry a collision margin: its 6 mm legs come out about 0.5 mm fatter)."""
    v = vehicle_shape()
    rng = np.random.default_rng(5)
    d = rng.normal(size=(4000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    ours = v.segment_hits(v.camera_B, d)
    inner, outer = _pybullet_hits(v, d, -0.001), _pybullet_hits(v, d, 0.001)
    assert inner.sum() > 100  # the directions do meet the vehicle, often
    assert np.all(ours[inner]) and np.all(outer[ours])
    assert np.array_equal(ours, v.ray_hits(d))  # a 1 m segment reaches past every part: same as the ray


def test_only_boxes_and_cylinders_of_one_colour_are_modelled():
    urdf = '<robot name="r"><link name="base"><visual><geometry><sphere radius="1"/></geometry></visual></link></robot>'
    with pytest.raises(ValueError, match="box and cylinder"):
        read_vehicle_shape(urdf)
    two = ('<robot name="r"><link name="base">'
           '<visual><geometry><box size="1 1 1"/></geometry><material name="a"><color rgba="1 1 1 1"/></material>'
           '</visual><visual><geometry><box size="1 1 1"/></geometry><material name="b"><color rgba="0 0 0 1"/>'
           '</material></visual></link></robot>')
    with pytest.raises(ValueError, match="one colour"):
        read_vehicle_shape(two)


@pytest.mark.parametrize("gimbal", [None, (-0.9, -0.9), (1.2, 0.3), (0.0, 1.3), (-1.4, 0.2)])
def test_the_vehicle_pybullet_draws_is_the_occluder_model(gimbal):
    """Pixels of the vehicle's grey in the full-frame TinyRenderer image against the pixel rays
    that meet the model (the opencv renderer paints those): the same shape up to edge pixels."""
    sets = () if gimbal is None else ("initial.aim_camera=false", f"initial.gimbal=[{gimbal[0]},{gimbal[1]}]")
    s = _system(*sets)
    try:
        p_WC, R_WC, R_BC = _pose(s)
        assert s.camera is not None and isinstance(s.plant, PyBulletPlant)  # the rendered camera on PyBullet
        tiny = s.camera.renderer.render(p_WC, R_WC)
        ocv = make_renderer("opencv", s.plant.client, s.profile, s.board).render(p_WC, R_WC, R_BC)
    finally:
        s.plant.close()
    grey = vehicle_shape().grey
    drawn, model = np.abs(tiny.astype(int) - grey) <= 2, ocv == grey
    assert model.sum() > 300  # the camera does see its landing gear and arms (1.7-6.4 % of the frame)
    assert (drawn & model).sum() / (drawn | model).sum() > 0.85


def test_landmarks_hidden_by_a_landing_gear_leg():
    """Far out and low, the board seen past a leg: the leg covers landmark 0 in the PyBullet image,
    the model says so, the analytic camera drops that landmark, and the episode counts it."""
    s = _system("initial.p_W=[11,0.3,4]")
    try:
        p_WC, R_WC, R_BC = _pose(s)
        hidden = s.hidden_by_vehicle(p_WC, R_WC, R_BC)
        assert s.camera is not None
        tiny = s.camera.renderer.render(p_WC, R_WC)
        cam = AnalyticCamera(s.profile, s.board, np.random.default_rng(0), noise_px=0.0, vehicle=vehicle_shape())
        obs_with, obs_without = cam.observe(0.0, p_WC, R_WC, R_BC), cam.observe(0.0, p_WC, R_WC)
    finally:
        s.plant.close()
    assert hidden.tolist() == [True, False, False, False]
    assert obs_without.valid.all() and obs_with.valid.tolist() == [False, True, True, True]
    # the disk of landmark 0 (its rim, distorted) in the image: vehicle grey inside it
    rim = s.profile.project((disk_samples_W(s.board)[0, 1:] - p_WC) @ R_WC, distort=True)
    u0, v0 = np.floor(rim.min(axis=0)).astype(int)
    u1, v1 = np.ceil(rim.max(axis=0)).astype(int)
    window = tiny[v0:v1 + 1, u0:u1 + 1]
    assert np.sum(np.abs(window.astype(int) - vehicle_shape().grey) <= 2) >= 2
    # only what is in the image counts: the camera turned about its x axis by pi sees none of it
    flip = np.diag([1.0, -1.0, -1.0])
    assert not hidden_landmarks(s.profile, disk_samples_W(s.board), vehicle_shape(), R_WC @ flip, p_WC,
                                R_BC @ flip).any()


def test_no_part_of_the_vehicle_in_view_is_nearer_than_the_near_plane():
    """PyBullet clips what lies nearer than 5 cm along the optical axis; the model does not. For
    |alpha|, |beta| <= 1.2 rad no surface point of the vehicle inside the pelican canvas (the
    widest view a renderer draws) is that near, so both see the same vehicle there."""
    from vision_hover.camera.gimbal import R_BC
    from vision_hover.camera.profile import load_profile
    from vision_hover.world.renderer import pinhole_canvas

    v = vehicle_shape()
    canvas = pinhole_canvas(load_profile("pelican"))
    rng = np.random.default_rng(0)
    surface = []
    for prim in v.primitives:
        if prim.kind == "box":
            u = rng.uniform(-1, 1, (5000, 3))
            face = rng.integers(0, 3, 5000)
            u[np.arange(5000), face] = np.sign(u[np.arange(5000), face])
        else:
            th = rng.uniform(0, 2 * np.pi, 5000)
            u = np.column_stack([np.cos(th), np.sin(th), rng.uniform(-1, 1, 5000)])
        surface.append(prim.centre_B + (u * prim.half) @ prim.R_BL.T)
    r_B = np.vstack(surface) - v.camera_B
    nearest = np.inf
    for alpha in np.linspace(-1.2, 1.2, 13):
        for beta in np.linspace(-1.2, 1.2, 13):
            r_C = r_B @ R_BC(alpha, beta)
            r_C = r_C[r_C[:, 2] > 1e-6]
            uv = r_C[:, :2] / r_C[:, 2:3] * np.diag(canvas.K)[:2] + canvas.K[:2, 2]
            inside = (uv >= 0).all(axis=1) & (uv[:, 0] < canvas.width) & (uv[:, 1] < canvas.height)
            nearest = min(nearest, r_C[inside, 2].min(initial=np.inf))
    assert 0.05 < nearest < 0.2  # in view (the camera does see it), beyond the 5 cm near plane


@pytest.mark.parametrize("profile_name", ["ci", "pelican"])
def test_windowed_vehicle_mask_equals_every_pixel_ray_tested(profile_name):
    """The opencv renderer tests each part only over the windows that can hold its image: an
    optimisation that must change no pixel against testing every pixel's ray, over random
    mountings within the joint limits."""
    from vision_hover.camera.gimbal import R_BC
    from vision_hover.camera.profile import load_profile
    from vision_hover.messages import LandmarkBoard
    from vision_hover.world.analytic_camera import AnalyticRenderer

    v = vehicle_shape()
    ren = AnalyticRenderer(load_profile(profile_name), LandmarkBoard(np.zeros((4, 3)), (0.5,) * 4), vehicle=v)
    rays = ren.pixel_rays_C()
    rng = np.random.default_rng(11)
    seen = 0
    mountings = [(0.0, 0.0), (-0.9, -0.9), *rng.uniform(-1.5, 1.5, (5, 2))]
    if profile_name == "pelican":  # every pixel ray of a 752x480 frame: one mounting is enough
        mountings = mountings[1:2]
    for alpha, beta in mountings:
        R = R_BC(alpha, beta)
        mask = ren.vehicle_mask(R)
        assert np.array_equal(mask, v.ray_hits(rays.reshape(-1, 3) @ R.T).reshape(mask.shape)), (alpha, beta)
        seen += mask.sum()
    assert seen > 0


@pytest.mark.parametrize("visual, match", [
    ("<visual><origin xyz='0 0 0'/></visual>", "without <geometry>"),
    ("<visual><geometry><cylinder radius='0.1'/></geometry></visual>", "radius and length"),
])
def test_an_incomplete_visual_is_one_clear_error(visual: str, match: str):
    with pytest.raises(ValueError, match=match):
        read_vehicle_shape(f'<robot name="r"><link name="base">{visual}</link></robot>')
