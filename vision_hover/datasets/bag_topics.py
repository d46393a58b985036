"""The topics of a run written as a ROS 2 bag or MCAP file, and the ROS 2 message types they use
(docs/outputs.md, "MCAP, ROS bags and Rerun", has the table).

Every declared channel of the log (:class:`~vision_hover.signal_log.Channel`) maps to one topic,
derived from its declaration (:func:`channel_topic`): the dotted name becomes the topic
(``est.R_WB`` -> ``/est/R_WB``) and the shape and frame choose the type -- a rotation (9 numbers,
frame ``X<-Y``, or 3 x 3) a ``geometry_msgs/QuaternionStamped``, a 3-vector in W or B a
``geometry_msgs/Vector3Stamped``, a scalar a ``std_msgs/Float64``, anything else a
``std_msgs/Float64MultiArray`` (the declaration -- units, frame, description -- goes into its
layout label). The sensor channels the ROS tools know get their ROS type and name instead
(:data:`SENSOR_TOPICS`: the gyro as ``sensor_msgs/Imu`` on ``/imu``, the altimeter as a
``geometry_msgs/PointStamped`` on ``/altimeter``). Besides the channels, a run writes the
composite topics of :data:`EXTRA_TOPICS` (tf, images, camera info, detections, poses, the board,
the scenario, the metrics, the exact clock).

Message objects are the ``rosbags`` ROS 2 Humble typestore's (:data:`TYPESTORE`); serialisation
(CDR, and ROS 1 for ``.bag`` files) and the schema text are the library's.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from rosbags.typesys import Stores, get_typestore

from vision_hover.datasets.estimates import quat_xyzw
from vision_hover.signal_log import Channel

Array = np.ndarray

TYPESTORE = get_typestore(Stores.ROS2_HUMBLE)
T = TYPESTORE.types

FRAME_IDS = {"W": "world", "B": "body", "T": "world_thesis", "C": "camera"}
"""tf frame ids of the frames of docs/conventions.md."""

IMAGE_TOPIC = "/camera/image_raw"
CAMERA_INFO_TOPIC = "/camera/camera_info"
DETECTIONS_TOPIC = "/camera/detections"
IMU_TOPIC = "/imu"
ALTIMETER_TOPIC = "/altimeter"
GIMBAL_TOPIC = "/gimbal/joint_states"
TF_TOPIC = "/tf"
TF_STATIC_TOPIC = "/tf_static"
TRUTH_POSE_TOPIC = "/truth/pose"
EST_POSE_TOPIC = "/est/pose"
LANDMARKS_TOPIC = "/landmarks"
SCENARIO_TOPIC = "/vision_hover/scenario"
CHANNELS_TOPIC = "/vision_hover/channels"
METRICS_TOPIC = "/vision_hover/metrics"
CLOCK_TOPIC = "/vision_hover/clock"
COMMAND_TOPIC = "/cmd/thrust"
"""The channel ``cmd.thrust`` (std_msgs/Float64 at each gyro sample), which a replay of the position-aware
measurement reads."""

SENSOR_TOPICS = {
    "meas.gyro_B": (IMU_TOPIC, "sensor_msgs/msg/Imu", "angular_velocity: the rate gyro omega_r in body "
                    "(orientation, acceleration: covariance[0] = -1, not measured)"),
    "meas.altitude": (ALTIMETER_TOPIC, "geometry_msgs/msg/PointStamped", "point.z: absolute altitude"),
}
"""Channels written with their ROS sensor type: channel -> (topic, type, what the message holds)."""

EXTRA_TOPICS = {
    TF_TOPIC: ("tf2_msgs/msg/TFMessage", "world -> body (truth), world -> body_est (estimated attitude at the true "
               "position), gimbal_base -> pan -> tilt (true pan, tilt angles); at every gyro sample"),
    TF_STATIC_TOPIC: ("tf2_msgs/msg/TFMessage", "body -> gimbal_base (camera offset, pi about x), tilt -> camera"),
    IMAGE_TOPIC: ("sensor_msgs/msg/Image", "the camera frame as delivered (mono8, lens-distorted), at exposure time"),
    CAMERA_INFO_TOPIC: ("sensor_msgs/msg/CameraInfo", "the camera profile: K, plumb_bob D, resolution; per frame"),
    DETECTIONS_TOPIC: ("visualization_msgs/msg/ImageMarker", "one circle per identified landmark (id = landmark "
                       "id, distorted px, to overlay the image); per frame"),
    GIMBAL_TOPIC: ("sensor_msgs/msg/JointState", "pan and tilt encoder angles [rad] (names pan, tilt) at every "
                   "encoder sample (frames and gyro samples)"),
    TRUTH_POSE_TOPIC: ("geometry_msgs/msg/PoseStamped", "true pose of body in world"),
    EST_POSE_TOPIC: ("geometry_msgs/msg/PoseStamped",
                     "observer attitude at the true position (attitude-only estimate)"),
    LANDMARKS_TOPIC: ("visualization_msgs/msg/MarkerArray", "the landmark board: one cylinder per landmark "
                      "(id, centre in world, diameter = 2 x radius); once at the start"),
    SCENARIO_TOPIC: ("std_msgs/msg/String", "the resolved scenario.yaml; once at the start"),
    CHANNELS_TOPIC: ("std_msgs/msg/String", "the channel declarations (JSON, as in log.npz); once at the start"),
    METRICS_TOPIC: ("std_msgs/msg/String", "metrics.json; once, at the end"),
    CLOCK_TOPIC: ("std_msgs/msg/Float64", "the exact float seconds of each stamp (ROS stamps are integer ns)"),
}
"""Composite topics: topic -> (type, what it holds)."""


@dataclass(frozen=True)
class Topic:
    """Where a channel goes: topic name, ROS 2 type, tf frame id."""

    name: str
    msgtype: str
    frame_id: str


def _frame_pair(frame: str) -> tuple[str, str] | None:
    if "<-" not in frame:
        return None
    to, _, fro = frame.partition("<-")
    return to.strip(), fro.strip()


def channel_topic(ch: Channel) -> Topic:
    """The one topic of a declared channel (module docstring)."""
    if ch.name in SENSOR_TOPICS:
        name, msgtype, _ = SENSOR_TOPICS[ch.name]
        return Topic(name, msgtype, "body" if msgtype.endswith("Imu") else "world")
    name = "/" + ch.name.replace(".", "/")
    pair = _frame_pair(ch.frame)
    if ch.shape in ((9,), (3, 3)) and pair is not None:
        return Topic(name, "geometry_msgs/msg/QuaternionStamped", FRAME_IDS.get(pair[0], pair[0]))
    if ch.shape == (3,) and ch.frame in ("W", "B", "T"):
        return Topic(name, "geometry_msgs/msg/Vector3Stamped", FRAME_IDS[ch.frame])
    if ch.shape == ():
        return Topic(name, "std_msgs/msg/Float64", FRAME_IDS.get(ch.frame, ch.frame))
    return Topic(name, "std_msgs/msg/Float64MultiArray", FRAME_IDS.get(ch.frame, ch.frame))


def topic_table(channels: dict[str, Channel]) -> list[tuple[str, str, str]]:
    """(topic, type, what it holds) of every channel in ``channels`` and every composite topic."""
    rows = []
    for ch in channels.values():
        topic = channel_topic(ch)
        what = SENSOR_TOPICS[ch.name][2] if ch.name in SENSOR_TOPICS else ch.description
        rows.append((topic.name, topic.msgtype.replace("/msg/", "/"), f"`{ch.name}`: {what} [{ch.units}]"))
    rows += [(name, msgtype.replace("/msg/", "/"), what) for name, (msgtype, what) in EXTRA_TOPICS.items()]
    return rows


# -- message builders -------------------------------------------------------------------------

def stamp(ns: int):
    return T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def header(ns: int, frame_id: str):
    return T["std_msgs/msg/Header"](stamp=stamp(ns), frame_id=frame_id)


def ns_of_stamp(s) -> int:
    """Integer ns of a ROS 2 (sec, nanosec) or ROS 1 (sec, nsec) stamp."""
    return int(s.sec) * 1_000_000_000 + int(getattr(s, "nanosec", getattr(s, "nsec", 0)))


def quaternion(R: Array):
    """A geometry_msgs Quaternion (x, y, z, w) of a rotation matrix."""
    x, y, z, w = quat_xyzw(R)
    return T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)


def vector3(v: Array | Sequence[float]):
    return T["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=float(v[2]))


def point(v: Array | Sequence[float]):
    return T["geometry_msgs/msg/Point"](x=float(v[0]), y=float(v[1]), z=float(v[2]))


def transform(ns: int, parent: str, child: str, R: Array, p: Array):
    tr = T["geometry_msgs/msg/Transform"](translation=vector3(p), rotation=quaternion(R))
    return T["geometry_msgs/msg/TransformStamped"](header=header(ns, parent), child_frame_id=child, transform=tr)


def pose(ns: int, frame_id: str, R: Array, p: Array):
    return T["geometry_msgs/msg/PoseStamped"](
        header=header(ns, frame_id), pose=T["geometry_msgs/msg/Pose"](position=point(p), orientation=quaternion(R)))


def string(text: str):
    return T["std_msgs/msg/String"](data=text)


def channel_message(ch: Channel, topic: Topic, ns: int, value: Array):
    """The message of one sample of a channel (:func:`channel_topic`)."""
    msgtype = topic.msgtype
    if msgtype == "sensor_msgs/msg/Imu":
        zero9 = np.zeros(9)
        unknown = np.array([-1.0, *([0.0] * 8)])  # covariance[0] = -1: the field is not measured
        return T[msgtype](header=header(ns, topic.frame_id), orientation=T["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=0.0, w=1.0), orientation_covariance=unknown, angular_velocity=vector3(value),
            angular_velocity_covariance=zero9, linear_acceleration=vector3(np.zeros(3)),
            linear_acceleration_covariance=unknown.copy())
    if msgtype == "geometry_msgs/msg/PointStamped":
        return T[msgtype](header=header(ns, topic.frame_id), point=point([0.0, 0.0, float(value)]))
    if msgtype == "geometry_msgs/msg/QuaternionStamped":
        return T[msgtype](header=header(ns, topic.frame_id), quaternion=quaternion(value))
    if msgtype == "geometry_msgs/msg/Vector3Stamped":
        return T[msgtype](header=header(ns, topic.frame_id), vector=vector3(value))
    if msgtype == "std_msgs/msg/Float64":
        return T[msgtype](data=float(value))
    flat = np.asarray(value, dtype=np.float64).reshape(-1)
    dim = T["std_msgs/msg/MultiArrayDimension"](
        label=f"{ch.name} [{ch.units}]{' in ' + ch.frame if ch.frame else ''}", size=len(flat), stride=len(flat))
    return T[msgtype](layout=T["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0), data=flat)
