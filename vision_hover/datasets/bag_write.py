"""A run written as an MCAP file, a ROS 2 bag or a ROS 1 bag (the topics:
:mod:`vision_hover.datasets.bag_topics`).

What goes in: the run's declared signal log (every channel on its one topic), the resolved
scenario, the metrics, and -- when the run was made with a :class:`SensorTap` attached to the
episode (``vision-hover run --mcap``) -- the camera images and every encoder sample, which the log
does not hold. A bag with them is what ``vision-hover process`` needs to reproduce the online
estimates bit for bit (:mod:`vision_hover.datasets.bag_read`); one exported later from
``log.npz`` alone (``vision-hover export``) has everything else.

Messages are written in stamp order. Stamps are integer ns (:func:`~vision_hover.datasets.layout.ns_of`);
the exact float seconds of each stamp go on ``/vision_hover/clock``. Serialisation and schemas
are the ``rosbags`` library's (CDR; ROS 1 by its converter); the MCAP container is the ``mcap``
library's.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vision_hover.camera.gimbal import CAMERA_OFFSET_B
from vision_hover.camera.profile import CameraProfile
from vision_hover.datasets import bag_topics as bt
from vision_hover.datasets.layout import ns_of
from vision_hover.geometry.rotations import Rx, Ry
from vision_hover.messages import AttitudeEstimate, CameraFrame, EncoderSample, FrameOutput, GyroSample, LandmarkBoard
from vision_hover.signal_log import SignalLog

Array = np.ndarray

BAG_FORMATS = ("mcap", "ros2", "ros1")
"""``mcap``: one ``.mcap`` file (ROS 2 schemas, CDR; Foxglove opens it as it is); ``ros2``: a
rosbag2 folder (sqlite3 storage, ``metadata.yaml``); ``ros1``: a ``.bag`` file."""

OUTPUT_NAMES = {"mcap": "run.mcap", "ros2": "run_ros2", "ros1": "run.bag", "rerun": "run.rrd"}
"""File (or folder) name of each export format inside a run folder."""

F_GIMBAL = np.diag([1.0, -1.0, -1.0])
"""Rotation body -> gimbal_base: pi about x (R_BC(alpha, beta) = F R_x(alpha) R_y(beta), (6.1))."""


@dataclass
class SensorTap:
    """An episode sink (:class:`vision_hover.episode.vision.EpisodeSink`) keeping what a bag needs
    beyond the log: each delivered image (exposure time, index, the image, the frame's encoders,
    the perception output) and every encoder sample, as the dataset recorder writes them
    (one per stamp, first one wins)."""

    keep_images: bool = True
    frames: list[tuple[float, int, Array | None, EncoderSample, FrameOutput]] = field(default_factory=list)
    encoders: list[tuple[int, float, float, float]] = field(default_factory=list)
    _last_ns: int = -1

    def _encoder(self, t: float, enc: EncoderSample) -> None:
        ns = ns_of(t)
        if ns > self._last_ns:
            self.encoders.append((ns, float(t), enc.alpha, enc.beta))
            self._last_ns = ns

    def on_frame(self, frame: CameraFrame, encoders: EncoderSample, output: FrameOutput) -> None:
        self._encoder(frame.t, encoders)
        image = np.array(frame.image, dtype=np.uint8, copy=True) if self.keep_images else None
        self.frames.append((frame.t, frame.index, image, encoders, output))

    def on_gyro(self, sample: GyroSample, encoders: EncoderSample, estimate: AttitudeEstimate) -> None:
        self._encoder(sample.t, encoders)


@dataclass
class RunContent:
    """What a run's export holds (module docstring)."""

    log: SignalLog
    scenario_yaml: str = ""
    metrics: dict[str, Any] | None = None
    profile: CameraProfile | None = None
    board: LandmarkBoard | None = None
    tap: SensorTap | None = None


def _camera_info(ns: int, p: CameraProfile):
    d = (list(p.distortion) + [0.0] * 5)[:5]
    K = np.array([p.fx, 0.0, p.cx, 0.0, p.fy, p.cy, 0.0, 0.0, 1.0])
    P = np.array([p.fx, 0.0, p.cx, 0.0, 0.0, p.fy, p.cy, 0.0, 0.0, 0.0, 1.0, 0.0])
    roi = bt.T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    return bt.T["sensor_msgs/msg/CameraInfo"](
        header=bt.header(ns, "camera"), height=p.height, width=p.width, distortion_model="plumb_bob",
        d=np.array(d, dtype=np.float64), k=K, r=np.eye(3).reshape(-1), p=P, binning_x=0, binning_y=0, roi=roi)


def _image(ns: int, image: Array):
    h, w = image.shape
    return bt.T["sensor_msgs/msg/Image"](header=bt.header(ns, "camera"), height=h, width=w, encoding="mono8",
                                         is_bigendian=0, step=w, data=np.ascontiguousarray(image).reshape(-1))


def _color(r: float, g: float, b: float, a: float = 1.0):
    return bt.T["std_msgs/msg/ColorRGBA"](r=r, g=g, b=b, a=a)


def _duration0():
    return bt.T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0)


def _detections(ns: int, uv: Array, valid: Array, profile: CameraProfile | None) -> list:
    ok = np.flatnonzero(valid > 0.5)
    if len(ok) == 0:
        return []
    px = uv.reshape(-1, 2)[ok]
    if profile is not None:
        px = profile.distort_pixels(px)  # the image is lens-distorted: overlay where the disks are
    out = []
    for i, (u, v) in zip(ok.tolist(), px.tolist(), strict=True):
        out.append(bt.T["visualization_msgs/msg/ImageMarker"](
            header=bt.header(ns, "camera"), ns="landmarks", id=int(i), type=0, action=0,
            position=bt.point([u, v, 0.0]), scale=4.0, outline_color=_color(0.0, 1.0, 0.0), filled=0,
            fill_color=_color(0.0, 0.0, 0.0, 0.0), lifetime=_duration0(), points=[], outline_colors=[]))
    return out


def _landmarks(ns: int, board: LandmarkBoard):
    markers = []
    empty = np.zeros(0, np.uint8)
    for i, (p, r) in enumerate(zip(board.points_W, board.radii, strict=True)):
        pose = bt.T["geometry_msgs/msg/Pose"](position=bt.point(p), orientation=bt.quaternion(np.eye(3)))
        markers.append(bt.T["visualization_msgs/msg/Marker"](
            header=bt.header(ns, "world"), ns="landmarks", id=i, type=3, action=0, pose=pose,  # 3: CYLINDER
            scale=bt.vector3([2.0 * r, 2.0 * r, 0.002]), color=_color(1.0, 1.0, 1.0), lifetime=_duration0(),
            frame_locked=False, points=[], colors=[], texture_resource="",
            texture=bt.T["sensor_msgs/msg/CompressedImage"](header=bt.header(ns, ""), format="", data=empty),
            uv_coordinates=[], text=str(i),
            mesh_resource="", mesh_file=bt.T["visualization_msgs/msg/MeshFile"](filename="", data=empty),
            mesh_use_embedded_materials=False))
    return bt.T["visualization_msgs/msg/MarkerArray"](markers=markers)


def _tf(msgs: list) -> Any:
    return bt.T["tf2_msgs/msg/TFMessage"](transforms=msgs)


def run_messages(content: RunContent) -> list[tuple[int, str, str, Any]]:
    """Every message of the run, (ns, topic, type, message), sorted by stamp (stable)."""
    log = content.log
    out: list[tuple[int, str, str, Any]] = []
    clock: dict[int, float] = {}
    channels = log.channels
    for name in log.names():
        ch = channels.get(name)
        if ch is None:
            continue
        topic = bt.channel_topic(ch)
        t, values = log.get(name)
        for tk, v in zip(t.tolist(), values, strict=True):
            ns = ns_of(tk)
            clock.setdefault(ns, tk)
            out.append((ns, topic.name, topic.msgtype, bt.channel_message(ch, topic, ns, v)))
    ns0 = min(clock) if clock else 0
    static = [(ns0, bt.SCENARIO_TOPIC, "std_msgs/msg/String", bt.string(content.scenario_yaml)),
              (ns0, bt.CHANNELS_TOPIC, "std_msgs/msg/String",
               bt.string(json.dumps([asdict(channels[n]) for n in sorted(channels)])))]
    if content.board is not None:
        static.append((ns0, bt.LANDMARKS_TOPIC, "visualization_msgs/msg/MarkerArray", _landmarks(ns0, content.board)))
    static.append((ns0, bt.TF_STATIC_TOPIC, "tf2_msgs/msg/TFMessage", _tf([
        bt.transform(ns0, "body", "gimbal_base", F_GIMBAL, CAMERA_OFFSET_B),
        bt.transform(ns0, "tilt", "camera", np.eye(3), np.zeros(3))])))
    out += _poses_and_tf(log)
    tap = content.tap
    if tap is not None:
        for ns, t_enc, a, b in tap.encoders:
            clock.setdefault(ns, t_enc)
            out.append((ns, bt.GIMBAL_TOPIC, "sensor_msgs/msg/JointState", bt.T["sensor_msgs/msg/JointState"](
                header=bt.header(ns, "gimbal_base"), name=["pan", "tilt"], position=np.array([a, b]),
                velocity=np.zeros(0), effort=np.zeros(0))))
    if tap is not None and tap.frames:
        for t_frame, _index, image, _enc, output in tap.frames:
            ns = ns_of(t_frame)
            clock.setdefault(ns, t_frame)
            if image is not None:
                out.append((ns, bt.IMAGE_TOPIC, "sensor_msgs/msg/Image", _image(ns, image)))
            if content.profile is not None:
                out.append((ns, bt.CAMERA_INFO_TOPIC, "sensor_msgs/msg/CameraInfo", _camera_info(ns, content.profile)))
            obs = output.observation
            for m in _detections(ns, np.nan_to_num(obs.uv.reshape(-1)), obs.valid.astype(float), content.profile):
                out.append((ns, bt.DETECTIONS_TOPIC, "visualization_msgs/msg/ImageMarker", m))
    elif content.profile is not None and "meas.uv" in log and "meas.valid" in log:
        (t_uv, uv), (_, valid) = log.get("meas.uv"), log.get("meas.valid")
        for tk, u, v in zip(t_uv.tolist(), uv, valid, strict=True):
            ns = ns_of(tk)
            out.append((ns, bt.CAMERA_INFO_TOPIC, "sensor_msgs/msg/CameraInfo", _camera_info(ns, content.profile)))
            for m in _detections(ns, np.nan_to_num(u), v, content.profile):
                out.append((ns, bt.DETECTIONS_TOPIC, "visualization_msgs/msg/ImageMarker", m))
    out += [(ns, bt.CLOCK_TOPIC, "std_msgs/msg/Float64", bt.T["std_msgs/msg/Float64"](data=tc))
            for ns, tc in clock.items()]
    out.sort(key=lambda m: m[0])
    if content.metrics is not None:
        last = out[-1][0] if out else ns0
        out.append((last, bt.METRICS_TOPIC, "std_msgs/msg/String",
                    bt.string(json.dumps(content.metrics, sort_keys=True, default=float))))
    return static + out


def _poses_and_tf(log: SignalLog) -> list[tuple[int, str, str, Any]]:
    """Truth and estimate poses and the dynamic tf tree, at the gyro samples."""
    if not all(n in log for n in ("truth.p_W", "truth.R_WB")):
        return []
    t, p = log.get("truth.p_W")
    _, R = log.get("truth.R_WB")
    R_est = log.get("est.R_WB")[1] if "est.R_WB" in log and len(log.get("est.R_WB")[0]) == len(t) else None
    gimbal = log.get("truth.gimbal")[1] if "truth.gimbal" in log and len(log.get("truth.gimbal")[0]) == len(t) \
        else None
    out = []
    for k, tk in enumerate(t.tolist()):
        ns = ns_of(tk)
        tfs = [bt.transform(ns, "world", "body", R[k], p[k])]
        out.append((ns, bt.TRUTH_POSE_TOPIC, "geometry_msgs/msg/PoseStamped", bt.pose(ns, "world", R[k], p[k])))
        if R_est is not None:
            tfs.append(bt.transform(ns, "world", "body_est", R_est[k], p[k]))
            out.append((ns, bt.EST_POSE_TOPIC, "geometry_msgs/msg/PoseStamped", bt.pose(ns, "world", R_est[k], p[k])))
        if gimbal is not None:
            a, b = gimbal[k]
            tfs += [bt.transform(ns, "gimbal_base", "pan", Rx(float(a)), np.zeros(3)),
                    bt.transform(ns, "pan", "tilt", Ry(float(b)), np.zeros(3))]
        out.append((ns, bt.TF_TOPIC, "tf2_msgs/msg/TFMessage", _tf(tfs)))
    return out


def write_bag(path: Path, fmt: str, content: RunContent) -> int:
    """Write ``content`` to ``path`` as ``fmt`` (:data:`BAG_FORMATS`); returns the message count."""
    if fmt not in BAG_FORMATS:
        raise ValueError(f"bag format '{fmt}' is not one of {', '.join(BAG_FORMATS)}")
    messages = run_messages(content)
    ts = bt.TYPESTORE
    if fmt == "mcap":
        from mcap.writer import Writer

        with open(path, "wb") as f:
            w = Writer(f)
            w.start(profile="ros2", library="vision_hover (mcap + rosbags)")
            schemas: dict[str, int] = {}
            chans: dict[str, int] = {}
            seq: dict[int, int] = {}
            for ns, topic, msgtype, msg in messages:
                if topic not in chans:
                    if msgtype not in schemas:
                        text = ts.generate_msgdef(msgtype, ros_version=2)[0]
                        schemas[msgtype] = w.register_schema(msgtype, "ros2msg", text.encode())
                    chans[topic] = w.register_channel(topic, "cdr", schemas[msgtype])
                cid = chans[topic]
                seq[cid] = seq.get(cid, -1) + 1
                w.add_message(cid, ns, bytes(ts.serialize_cdr(msg, msgtype)), ns, seq[cid])
            w.finish()
    elif fmt == "ros2":
        from rosbags.rosbag2 import StoragePlugin
        from rosbags.rosbag2 import Writer as Writer2

        with Writer2(path, version=9, storage_plugin=StoragePlugin.SQLITE3) as w2:
            conns: dict[str, Any] = {}
            for ns, topic, msgtype, msg in messages:
                if topic not in conns:
                    conns[topic] = w2.add_connection(topic, msgtype, typestore=ts)
                w2.write(conns[topic], ns, ts.serialize_cdr(msg, msgtype))
    else:
        from rosbags.rosbag1 import Writer as Writer1

        with Writer1(path) as w1:
            conns = {}
            for ns, topic, msgtype, msg in messages:
                if topic not in conns:
                    conns[topic] = w1.add_connection(topic, msgtype, typestore=ts)
                w1.write(conns[topic], ns, ts.serialize_ros1(msg, msgtype))
    return len(messages)
