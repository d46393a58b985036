"""numba compiles a kernel once per argument types (DESIGN.md): a caller that passes other types
(a 1-D empty array where the kernel indexes H[i, j], an F-ordered or int array) gets a second
compilation, which may not type at all -- inside a branch no test took (issue 12). Here a fresh
process drives the pipeline through every path its callers take (cold start, windows, full frame,
partial set, no contrast, no lock yet, heavy noise, the numpy/cv2 verification, the blob
properties) at both profiles; every compiled kernel must then hold exactly the one signature the
kernel tests exercise."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

SCRIPT = r"""
import json
import numba
import numpy as np
from vision_hover.camera.profile import load_profile
from vision_hover.perception import blob_kernels, geometry_kernels, search_kernels, window_kernels
from vision_hover.testing import synthetic as syn
from vision_hover.perception.board_geometry import homography
from vision_hover.testing.perception_faults import noisy_image, run_fault_matrix
from vision_hover.perception.identify import Identifier
from vision_hover.perception.pipeline import LandmarkPerception
from vision_hover.messages import CameraFrame
from vision_hover.perception.undistort import Lens

board = syn.example_board()
paths = set()
for name in ("ci", "pelican"):
    prof = load_profile(name)
    run_fault_matrix(prof, board, seed=1, sequences=1, frames_per_sequence=6, clean_after=2)
    per = LandmarkPerception(prof, board)
    ground = np.full((prof.height, prof.width), 38, np.uint8)
    rng = np.random.default_rng(0)
    R, p = syn.random_view(rng, prof, board)
    frames = [ground, noisy_image(ground, rng, 25.0, 2.0, 0.0), syn.render_board(prof, board, R, p)]
    frames.append(noisy_image(frames[-1], rng, 25.0, 2.0, 0.0))
    u, v = prof.project(syn.to_camera(board.points_W[:1], R, p), distort=True)[0]
    hide = syn.ImageDisk(u, v, 0.6 * prof.fx * board.radii[0] / np.linalg.norm(p) + 4.0, syn.GROUND_LEVEL)
    frames.append(syn.render_board(prof, board, R, p, extras=(hide,)))  # landmark 0 hidden: a partial set
    for k, img in enumerate(frames):
        per.update(CameraFrame(k / 30, k, img), per.predict(np.eye(3)))
        paths.add(per.last_path)
    for b in per.last_blobs:
        b.elliptic(0.85, 1.12, 1.0), b.ellipse_ratio
    per.lens.undistort_point(3.0, 4.0)
    per.lens.undistort(np.array([[-2.0, 5.0], [10.0, 10.0]]))
    # the numpy / cv2 verification (a corrected point off the image): here through a lens array
    # whose width stops short of the rightmost landmark, with the arrays a cold start passes
    lens = Lens(prof)
    lens.params = lens.params.copy()
    idf = per.identifier
    disks = idf.imager(homography(idf.xy, syn.true_centres_px(prof, board, R, p)))
    lens.params[9] = float(disks.centroid[:, 0].max())
    Identifier(lens, board).verify(disks.centroid, disks.area, disks.cov)
sigs = {}
for mod in (blob_kernels, geometry_kernels, window_kernels, search_kernels):
    for k, v in vars(mod).items():
        if isinstance(v, numba.core.registry.CPUDispatcher) and v.__module__ == mod.__name__:
            sigs[mod.__name__.rsplit(".", 1)[-1] + "." + k] = [str(s) for s in v.signatures]
print(json.dumps({"paths": sorted(paths), "signatures": sigs}))
"""

CALLED_FROM_PYTHON = [
    "blob_kernels.grey_levels",
    "blob_kernels.blobs_in_window",
    "geometry_kernels.undistort_one",
    "geometry_kernels.undistort_px",
    "geometry_kernels.homography4",
    "geometry_kernels.metric_check",
    "geometry_kernels.disk_images",
    "geometry_kernels.shape_residuals",
    "geometry_kernels.verify_track",
    "geometry_kernels.offset_plausible",
    "window_kernels.window_stage",
    "window_kernels.rotation_prediction",
    "window_kernels.shape_ok",
    "window_kernels.elliptic",
    "window_kernels.ellipse_ratio",
    "search_kernels.cold_start_search",
    "search_kernels.square_to_quad",
]


@pytest.fixture(scope="module")
def reached() -> dict:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_DISABLE_JIT"}
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_the_script_takes_every_pipeline_path(reached):
    assert {"cold start", "windows", "full frame", "partial", "no contrast"} <= set(reached["paths"])


def test_every_kernel_is_compiled_for_one_signature(reached):
    many = {k: v for k, v in reached["signatures"].items() if len(v) > 1}
    assert not many, many


def test_every_kernel_the_python_code_calls_was_reached(reached):
    missing = [k for k in CALLED_FROM_PYTHON if not reached["signatures"].get(k)]
    assert not missing, missing
