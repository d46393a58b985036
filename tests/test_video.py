"""--video writer: an mp4 that reads back with one picture per frame; frames missing ids
are visibly marked (red border) and detections are drawn where the landmarks are."""

from __future__ import annotations

from typing import Any

import imageio.v2 as imageio
import numpy as np
import pytest

from vision_hover.camera.profile import load_profile
from vision_hover.episode import video
from vision_hover.messages import CameraFrame
from vision_hover.perception.pipeline import LandmarkPerception
from vision_hover.testing import synthetic as syn

BOARD = syn.example_board()


def _border_redness(pic: np.ndarray) -> float:
    band = np.concatenate([pic[:3].reshape(-1, 3), pic[-3:].reshape(-1, 3)]).astype(float)
    return float(np.mean(band[:, 0] - band[:, 1]))


def test_video_reads_back_and_marks_frames_without_the_full_set(tmp_path):
    prof = load_profile("ci")
    per = LandmarkPerception(prof, BOARD)
    p = np.array([0.0, 0.0, 8.0])
    path = tmp_path / "camera.mp4"
    marked, drawn = [], []
    with video.VideoSink(path, prof) as sink:
        for k in range(8):
            R = syn.look_at(p, [0.9 * k, 0.0, 0.0])  # the view pans until landmarks leave
            frame = CameraFrame(k / 30, k, syn.render_board(prof, BOARD, R, p))
            obs = per.update(frame)
            drawn.append(sink.add(frame, obs, obs.uv + 2.0))
            marked.append(not obs.full_set)
    assert any(marked) and not all(marked)
    assert sink.frames == 8 and sink.marked_frames == sum(marked)
    reader: Any = imageio.get_reader(str(path))  # a Reader; imageio types it as an array
    frames = [f for f in reader]  # not list(reader): it asks len(), which is inf for ffmpeg
    reader.close()
    assert len(frames) == 8
    assert frames[0].shape == drawn[0].shape and drawn[0].shape[1] >= 560
    for pic, m in zip(frames, marked, strict=True):  # decoded (lossy) pictures keep the mark
        assert (_border_redness(pic) > 80) == m


def test_detections_are_drawn_at_the_landmarks(tmp_path):
    prof = load_profile("ci")
    R, p = syn.random_view(np.random.default_rng(0), prof, BOARD)
    frame = CameraFrame(0.0, 0, syn.render_board(prof, BOARD, R, p))
    obs = LandmarkPerception(prof, BOARD).update(frame)
    with video.VideoSink(tmp_path / "v.mp4", prof) as sink:
        pic = sink.draw(frame, obs)
    s = sink.scale
    for u, v in prof.distort_pixels(obs.uv):
        cu, cv_ = round((u + 0.5) * s - 0.5), round((v + 0.5) * s - 0.5)
        ring = pic[cv_ - 10 : cv_ + 11, cu - 10 : cu + 11].reshape(-1, 3).astype(int)
        assert np.any((ring[:, 1] > 180) & (ring[:, 0] < 120))  # green circle around it


def test_a_frame_after_close_is_one_clear_error(tmp_path):
    prof = load_profile("ci")
    p = np.array([0.0, 0.0, 8.0])
    frame = CameraFrame(0.0, 0, syn.render_board(prof, BOARD, syn.look_at(p, [0.0, 0.0, 0.0]), p))
    obs = LandmarkPerception(prof, BOARD).update(frame)
    sink = video.VideoSink(tmp_path / "camera.mp4", prof)
    sink.close()
    with pytest.raises(ValueError, match="the video is closed"):
        sink.add(frame, obs)
