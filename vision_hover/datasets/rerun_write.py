"""A run as a Rerun recording (``.rrd``, ``rerun run.rrd`` opens it), one timeline ``sim_time`` on
the simulation clock.

Entities (docs/outputs.md):

- ``world/landmarks``: the board (points at the centres, radius, label = id), static;
- ``world/truth/body`` and ``world/estimate/body``: the vehicle's true pose and the estimated
  attitude at the true position (the estimate is attitude only), at every gyro sample;
  ``.../body/camera``: the camera on the gimbal (pan-tilt angles: true / encoders), with its
  pinhole (the profile's K and resolution: a frustum in the 3D view);
- ``camera/image``: each delivered frame (when the run kept them: ``run --rerun``), with
  ``camera/image/detections`` (identified landmarks, distorted px, labelled by id) and
  ``camera/image/predicted`` (the gyro-propagated prediction handed to perception, boxes of the
  tracking gate, :class:`~vision_hover.perception.pipeline.PerceptionConfig.gate_fraction`);
- ``plots/...``: attitude error [deg] and bias error [rad/s] of the observer, the commands
  (thrust, torque, gimbal rates), the height estimate.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from vision_hover.camera.gimbal import CAMERA_OFFSET_B, R_BC
from vision_hover.datasets.bag_write import RunContent
from vision_hover.geometry.rotations import angle_between

Array = np.ndarray

TIMELINE = "sim_time"


def _pinhole(rr, profile) -> Any:
    return rr.Pinhole(image_from_camera=profile.K, resolution=[profile.width, profile.height],
                      camera_xyz=rr.ViewCoordinates.RDF, image_plane_distance=0.3)


def write_rerun(path: Path, content: RunContent) -> Path:
    """Write ``content`` as a Rerun recording at ``path``."""
    import rerun as rr

    rec = rr.RecordingStream("vision_hover")
    rec.save(path)
    log = content.log
    profile, board = content.profile, content.board
    if board is not None:
        rec.log("world/landmarks", rr.Points3D(board.points_W, radii=np.asarray(board.radii),
                                               labels=[str(i) for i in range(len(board.radii))]), static=True)
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    def series(entity: str, t: Array, values: Array) -> None:
        rec.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                         columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=float)))

    if "truth.p_W" in log and "truth.R_WB" in log:
        t, p = log.get("truth.p_W")
        R = log.get("truth.R_WB")[1].reshape(-1, 3, 3)
        rec.send_columns("world/truth/body", indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                         columns=rr.Transform3D.columns(translation=p, mat3x3=R))
        if "truth.gimbal" in log:
            tg, g = log.get("truth.gimbal")
            rec.send_columns("world/truth/body/camera", indexes=[rr.TimeColumn(TIMELINE, duration=tg)],
                             columns=rr.Transform3D.columns(
                                 translation=np.tile(CAMERA_OFFSET_B, (len(tg), 1)),
                                 mat3x3=np.array([R_BC(float(a), float(b)) for a, b in g])))
        if "est.R_WB" in log and len(log.get("est.R_WB")[0]) == len(t):
            R_est = log.get("est.R_WB")[1].reshape(-1, 3, 3)
            rec.send_columns("world/estimate/body", indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                             columns=rr.Transform3D.columns(translation=p, mat3x3=R_est))
            series("plots/attitude_error_deg", t, np.degrees(angle_between(R_est, R)))
        if "est.bias_B" in log and "truth.bias_B" in log:
            tb, b = log.get("est.bias_B")
            series("plots/bias_error_rad_s", tb, np.linalg.norm(b - log.get("truth.bias_B")[1], axis=1))
        rec.send_columns("world/truth/trajectory", indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                         columns=rr.Points3D.columns(positions=p))
    if profile is not None:
        rec.log("world/truth/body/camera", _pinhole(rr, profile), static=True)
        rec.log("world/estimate/body/camera", _pinhole(rr, profile), static=True)
    for name, entity in (("cmd.thrust", "plots/cmd/thrust_N"), ("cmd.torque_B", "plots/cmd/torque_B_Nm"),
                         ("cmd.gimbal_rates", "plots/cmd/gimbal_rates_rad_s"), ("est.height", "plots/est/height")):
        if name in log:
            tc, v = log.get(name)
            v = np.asarray(v, dtype=float).reshape(len(tc), -1)
            for j in range(v.shape[1]):
                series(f"{entity}/{j}", tc, v[:, j])
    tap = content.tap
    if tap is not None:
        gate = None if profile is None else 0.04 * profile.width  # PerceptionConfig.gate_fraction (default)
        for t_f, _index, image, _enc, output in tap.frames:
            rec.set_time(TIMELINE, duration=t_f)
            if image is not None:
                rec.log("camera/image", rr.Image(image))
            obs = output.observation
            ok = np.flatnonzero(obs.valid)
            uv = obs.uv.reshape(-1, 2)[ok]
            if profile is not None and len(ok):
                uv = profile.distort_pixels(uv)
            rec.log("camera/image/detections", rr.Points2D(uv, radii=2.0, labels=[str(i) for i in ok],
                                                         class_ids=ok))
            pred = output.prediction
            if pred is not None and profile is not None and gate is not None:
                pred = np.asarray(pred, dtype=float).reshape(-1, 2)
                keep = np.flatnonzero(np.all(np.isfinite(pred), axis=1))
                if len(keep):
                    centres = profile.distort_pixels(pred[keep])
                    boxes = rr.Boxes2D(centers=centres, half_sizes=np.full((len(keep), 2), gate),
                                       labels=[str(i) for i in keep])
                    rec.log("camera/image/predicted", boxes)
    if "meas.encoders" in log:
        te, e = log.get("meas.encoders")
        rec.send_columns("world/estimate/body/camera", indexes=[rr.TimeColumn(TIMELINE, duration=te)],
                         columns=rr.Transform3D.columns(translation=np.tile(CAMERA_OFFSET_B, (len(te), 1)),
                                                        mat3x3=np.array([R_BC(float(a), float(b)) for a, b in e])))
    rec.flush()
    rec.disconnect()
    return Path(path)
