"""Read a bag as a dataset: ROS 1 ``.bag`` files, ROS 2 bag folders (sqlite3 or mcap storage)
and bare ``.mcap`` files, through ``rosbags`` (no ROS install; a bare ``.mcap`` file, which
``rosbags`` opens only inside a bag folder, is read with the ``mcap`` reader and its messages
decoded by ``rosbags`` from the file's own schemas), into the
:class:`~vision_hover.datasets.reader.Dataset` that :func:`~vision_hover.datasets.replay.replay`
runs -- the same perception and observer as the EuRoC path.

Topics (defaults: the names :mod:`vision_hover.datasets.bag_write` writes; datasets/README.md):

- images (``--image-topic``, ``/camera/image_raw``): ``sensor_msgs/Image`` (mono8 / 8UC1 as they
  are; rgb8, bgr8, rgba8, bgra8, mono16 converted to 8-bit grey) or ``sensor_msgs/CompressedImage``
  (png, jpeg); required;
- gyro (``--imu-topic``, ``/imu``): ``sensor_msgs/Imu``, its angular velocity; required;
- gimbal (``--gimbal-topic``, ``/gimbal/joint_states``): ``sensor_msgs/JointState`` with joints
  ``pan`` and ``tilt`` (else its first two positions); without it the camera is fixed at T_BS;
- altimeter (``/altimeter``): ``geometry_msgs/PointStamped`` (z) or ``std_msgs/Float64``; optional;
- camera calibration: ``--calibration FILE`` (a camera ``sensor.yaml``, datasets/README.md), else
  ``sensor_msgs/CameraInfo`` on ``/camera/camera_info`` (plumb_bob; T_BS = the gimbal's zero);
- landmarks: ``--landmarks FILE`` (``landmarks.yaml``), else the ``visualization_msgs/MarkerArray``
  on ``/landmarks``;
- optional: ground truth ``/truth/pose`` (``geometry_msgs/PoseStamped``, with ``/truth/v_W`` and
  ``/truth/bias_B`` when present), the estimator settings ``/vision_hover/scenario``, the
  exact seconds of each stamp ``/vision_hover/clock`` and the commanded thrust ``/cmd/thrust``
  (``std_msgs/Float64``; without it the observer reads Lemma 24's R_m, not the position-aware measurement).

Stamps: the header stamp where the message has one, else the bag's time. A bad bag -- missing,
not a bag, truncated, a topic missing or of another type, an encoding we do not handle, stamps
out of order -- gives one line naming the file or topic and what is allowed; a bad message is a
bad item (skipped with ``--skip-bad``, :class:`~vision_hover.datasets.csvio.Issues`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from vision_hover import yaml_loader
from vision_hover.camera.gimbal import CAMERA_OFFSET_B, R_BC
from vision_hover.camera.profile import CameraProfile
from vision_hover.datasets import bag_topics as bt
from vision_hover.datasets.calibration import CameraCalibration, read_camera_yaml, read_landmarks_yaml
from vision_hover.datasets.csvio import Issues
from vision_hover.datasets.reader import Dataset, FrameRef, Series
from vision_hover.errors import DataError
from vision_hover.messages import LandmarkBoard

Array = np.ndarray

BAG_KINDS = "a ROS 1 .bag file, a ROS 2 bag folder (metadata.yaml; sqlite3 or mcap storage) or an .mcap file"

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
IMAGE_ENCODINGS = ("mono8", "8UC1", "rgb8", "bgr8", "rgba8", "bgra8", "mono16")
COMPRESSED_FORMATS = ("png", "jpeg", "jpg")


@dataclass(frozen=True)
class BagTopics:
    """The topics ``process`` reads (module docstring)."""

    image: str = bt.IMAGE_TOPIC
    imu: str = bt.IMU_TOPIC
    gimbal: str = bt.GIMBAL_TOPIC
    altimeter: str = bt.ALTIMETER_TOPIC
    camera_info: str = bt.CAMERA_INFO_TOPIC
    landmarks: str = bt.LANDMARKS_TOPIC
    truth: str = bt.TRUTH_POSE_TOPIC
    command: str = bt.COMMAND_TOPIC


def _norm(msgtype: str) -> str:
    """ROS 1 names (``sensor_msgs/Image``) as ROS 2's (``sensor_msgs/msg/Image``)."""
    return msgtype if "/msg/" in msgtype or "/" not in msgtype else msgtype.replace("/", "/msg/", 1)


def is_bag(path: Path) -> bool:
    """Whether ``path`` looks like a bag (rather than a dataset folder)."""
    return path.suffix in (".bag", ".mcap") or (path / "metadata.yaml").is_file()


def _messages(path: Path, topics: set[str]
              ) -> tuple[dict[str, str], Iterator[tuple[str, int, Any]], Callable[[], None]]:
    """(topic -> type of every topic in the bag, an iterator of (topic, bag ns, message) over
    ``topics``, a function that closes the bag); one DataError for a path that is not a readable
    bag."""
    if not path.exists():
        raise DataError(f"'{path}': no such bag (allowed: {BAG_KINDS})")
    if path.is_file() and path.suffix == ".mcap":
        return _mcap_messages(path, topics)
    if (path.is_file() and path.suffix == ".bag") or (path.is_dir() and (path / "metadata.yaml").is_file()):
        return _rosbags_messages(path, topics)
    raise DataError(f"'{path}' is not a bag (allowed: {BAG_KINDS})")


def _rosbags_messages(path: Path, topics: set[str]):
    from rosbags.highlevel import AnyReader

    reader = AnyReader([path], default_typestore=bt.TYPESTORE)
    try:
        reader.open()
    except Exception as exc:
        raise DataError(f"'{path}': not a readable bag ({' '.join(str(exc).split())}; allowed: {BAG_KINDS})") from exc
    types = {c.topic: _norm(c.msgtype) for c in reader.connections}

    def gen():
        try:
            conns = [c for c in reader.connections if c.topic in topics]
            for conn, ns, raw in reader.messages(connections=conns):
                yield conn.topic, int(ns), reader.deserialize(raw, conn.msgtype)
        except DataError:
            raise
        except Exception as exc:  # a truncated or damaged file
            raise DataError(f"'{path}': cannot be read to its end ({' '.join(str(exc).split())}); "
                            "the bag is truncated or damaged") from exc
        finally:
            close()

    def close() -> None:
        if reader.stack is not None:
            reader.close()

    return types, gen(), close


def _mcap_messages(path: Path, topics: set[str]):
    from mcap.reader import make_reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    f = open(path, "rb")  # noqa: SIM115 (closed by the generator)
    try:
        reader = make_reader(f)
        summary = reader.get_summary()
    except Exception as exc:
        f.close()
        raise DataError(f"'{path}': not a readable MCAP file, truncated or damaged ({' '.join(str(exc).split())}; "
                        "allowed: a complete .mcap file, as a finished recording leaves it)") from exc
    if summary is None:
        f.close()
        raise DataError(f"'{path}': the MCAP file has no summary (truncated: the recording did not finish)")
    store = get_typestore(Stores.EMPTY)
    types: dict[str, str] = {}
    for ch in summary.channels.values():
        schema = summary.schemas.get(ch.schema_id)
        if schema is None or schema.encoding != "ros2msg" or ch.message_encoding != "cdr":
            continue
        types[ch.topic] = schema.name
        try:
            store.register(get_types_from_msg(schema.data.decode(), schema.name))
        except Exception:  # a schema rosbags cannot parse: that topic stays unreadable
            types[ch.topic] = f"{schema.name} (unparsable schema)"

    def gen():
        try:
            for _, ch, msg in reader.iter_messages(topics=sorted(topics), log_time_order=True):
                yield ch.topic, int(msg.log_time), store.deserialize_cdr(msg.data, types[ch.topic])
        except DataError:
            raise
        except Exception as exc:
            raise DataError(f"'{path}': cannot be read to its end ({' '.join(str(exc).split())}); "
                            "the file is truncated or damaged") from exc
        finally:
            f.close()

    return types, gen(), f.close


def _stamp_ns(msg: Any, bag_ns: int) -> int:
    h = getattr(msg, "header", None)
    return bag_ns if h is None else bt.ns_of_stamp(h.stamp)


def image_of(msg: Any, msgtype: str) -> tuple[Array | None, str | None]:
    """The 8-bit grey image of an Image/CompressedImage message, or (None, reason)."""
    if msgtype.endswith("CompressedImage"):
        fmt = str(msg.format).split(";")[0].strip().lower()
        if fmt not in COMPRESSED_FORMATS and not any(k in fmt for k in COMPRESSED_FORMATS):
            return None, f"compressed format '{msg.format}' is not handled (allowed: {', '.join(COMPRESSED_FORMATS)})"
        image = cv2.imdecode(np.asarray(msg.data, dtype=np.uint8), cv2.IMREAD_GRAYSCALE)
        return (None, "the compressed image cannot be decoded") if image is None else (image, None)
    enc, h, w, step = str(msg.encoding), int(msg.height), int(msg.width), int(msg.step)
    channels = {"mono8": 1, "8UC1": 1, "rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4, "mono16": 2}.get(enc)
    if channels is None:
        return None, f"image encoding '{enc}' is not handled (allowed: {', '.join(IMAGE_ENCODINGS)})"
    data = np.asarray(msg.data, dtype=np.uint8)
    if step < w * channels or data.size < step * h:
        return None, f"image data of {data.size} bytes does not fill {w}x{h} {enc} (step {step})"
    rows = data[: step * h].reshape(h, step)[:, : w * channels]
    if enc == "mono16":
        px = rows.reshape(h, w, 2).view(">u2" if msg.is_bigendian else "<u2")[..., 0]
        return (px >> 8).astype(np.uint8), None
    if channels == 1:
        return rows.copy(), None  # owned and writable: the kernels are compiled for that array type
    code = {"rgb8": cv2.COLOR_RGB2GRAY, "bgr8": cv2.COLOR_BGR2GRAY, "rgba8": cv2.COLOR_RGBA2GRAY,
            "bgra8": cv2.COLOR_BGRA2GRAY}[enc]
    return cv2.cvtColor(rows.reshape(h, w, channels), code), None


@dataclass
class BagImages:
    """The decoder :func:`~vision_hover.datasets.replay.replay` takes frames from: each frame's
    message, decoded when asked for (``(image, None)`` or ``(None, reason)``, in order)."""

    messages: list[tuple[Any, str]] = field(default_factory=list)
    shape: tuple[int, int] = (0, 0)
    _next: int = 0

    def next(self) -> tuple[Array | None, str | None]:
        msg, msgtype = self.messages[self._next]
        self.messages[self._next] = (None, msgtype)  # let the image go
        self._next += 1
        try:
            image, reason = image_of(msg, msgtype)
        except Exception as exc:  # reported as this frame's problem, as a dataset's corrupt PNG is
            return None, f"image cannot be decoded ({' '.join(str(exc).split())})"
        if image is not None and image.shape != self.shape:
            return None, (f"image is {image.shape[1]}x{image.shape[0]}, the calibration says "
                          f"{self.shape[1]}x{self.shape[0]}")
        return image, reason

    def close(self) -> None:
        self.messages.clear()


def _profile_from_info(msg: Any, name: str, rate_hz: float) -> CameraProfile:
    model = str(msg.distortion_model)
    if model not in ("plumb_bob", "rational_polynomial", "") and len(msg.d):
        raise DataError(f"{bt.CAMERA_INFO_TOPIC}: distortion model '{model}' is not handled (allowed: plumb_bob)")
    d = [float(x) for x in msg.d][:5]
    d += [0.0] * (5 - len(d))
    K = [float(x) for x in msg.k]
    if K[0] <= 0 or K[4] <= 0:
        raise DataError(f"{bt.CAMERA_INFO_TOPIC}: K = {K} is not allowed: fx, fy must be > 0")
    return CameraProfile(name, int(msg.width), int(msg.height), K[0], K[4], K[2], K[5], tuple(d), rate_hz)


def _board_from_markers(msg: Any, topic: str, issues: Issues) -> LandmarkBoard:
    found: dict[int, tuple[Array, float]] = {}
    for m in msg.markers:
        p = m.pose.position
        found[int(m.id)] = (np.array([p.x, p.y, p.z], dtype=float), float(m.scale.x) / 2.0)
    missing = [i for i in range(4) if i not in found]
    if missing:
        raise DataError(f"{topic}: landmark ids {missing} missing (a MarkerArray with ids 0..3, centre in world, "
                        "scale.x = diameter; or --landmarks FILE)")
    X = np.array([found[i][0] for i in range(4)])
    return LandmarkBoard(X, tuple(found[i][1] for i in range(4)))


def _gimbal_angles(msg: Any, topic: str) -> tuple[float, float] | str:
    names = list(msg.name)
    pos = [float(x) for x in msg.position]
    if "pan" in names and "tilt" in names:
        return pos[names.index("pan")], pos[names.index("tilt")]
    if len(pos) >= 2:
        return pos[0], pos[1]
    return "needs two positions (joints pan and tilt)"


def read_bag(path: Path | str, topics: BagTopics | None = None, calibration: Path | None = None,
             landmarks: Path | None = None, skip_bad: bool = False) -> tuple[Dataset, BagImages]:
    """Read the bag at ``path`` (module docstring) into a dataset and its image decoder."""
    path = Path(path)
    tp = topics or BagTopics()
    wanted = {tp.image, tp.imu, tp.gimbal, tp.altimeter, tp.camera_info, tp.landmarks, tp.truth,
              "/truth/v_W", "/truth/bias_B", bt.SCENARIO_TOPIC, bt.CLOCK_TOPIC, tp.command}
    types, stream, close = _messages(path, wanted)
    try:
        return _read(path, tp, types, stream, calibration, landmarks, skip_bad)
    finally:
        close()


def _read(path: Path, tp: BagTopics, types: dict[str, str], stream: Iterator[tuple[str, int, Any]],
          calibration: Path | None, landmarks: Path | None, skip_bad: bool) -> tuple[Dataset, BagImages]:
    issues = Issues(skip_bad=skip_bad)
    allowed = [
        (tp.image, IMAGE_TYPES), (tp.imu, ("sensor_msgs/msg/Imu",)), (tp.gimbal, ("sensor_msgs/msg/JointState",)),
        (tp.altimeter, ("geometry_msgs/msg/PointStamped", "std_msgs/msg/Float64")),
        (tp.camera_info, ("sensor_msgs/msg/CameraInfo",)), (tp.landmarks, ("visualization_msgs/msg/MarkerArray",)),
        (tp.truth, ("geometry_msgs/msg/PoseStamped",)), (bt.SCENARIO_TOPIC, ("std_msgs/msg/String",)),
        (bt.CLOCK_TOPIC, ("std_msgs/msg/Float64",)), (tp.command, ("std_msgs/msg/Float64",)),
    ]
    present = ", ".join(sorted(types)) or "none"
    for role, topic, flag in (("images", tp.image, "--image-topic"), ("gyro", tp.imu, "--imu-topic")):
        if topic not in types:
            raise DataError(f"{path}: no {role} topic '{topic}' (choose one with {flag}; the bag has: {present})")
    if calibration is None and tp.camera_info not in types:
        raise DataError(f"{path}: no camera calibration: neither --calibration FILE (a camera sensor.yaml) nor a "
                        f"sensor_msgs/CameraInfo topic '{tp.camera_info}'")
    if landmarks is None and tp.landmarks not in types:
        raise DataError(f"{path}: no landmark board: neither --landmarks FILE (landmarks.yaml) nor a "
                        f"visualization_msgs/MarkerArray topic '{tp.landmarks}'")
    for topic, ok in allowed:
        if topic in types and types[topic] not in ok:
            raise DataError(f"{path}: topic '{topic}' has type {types[topic]}; allowed: {', '.join(ok)}")
    ns_seen: dict[str, int] = {}
    count: dict[str, int] = {}
    rows: dict[str, list] = {k: [] for k in ("imu", "gimbal", "alt", "truth", "v", "b", "cmd")}
    frames: list[FrameRef] = []
    images = BagImages()
    clock: dict[int, float] = {}
    info = board_msg = scenario_text = None
    for topic, bag_ns, msg in stream:
        k = count[topic] = count.get(topic, -1) + 1
        where = f"{path.name}: topic '{topic}' message {k}"
        if topic == bt.CLOCK_TOPIC:
            clock[bag_ns] = float(msg.data)
            continue
        if topic == bt.SCENARIO_TOPIC:
            scenario_text = str(msg.data)
            continue
        if topic == tp.landmarks:
            board_msg = board_msg or msg
            continue
        if topic == tp.camera_info:
            info = info or msg
            continue
        ns = _stamp_ns(msg, bag_ns)
        if ns < 0:
            issues.bad(where, f"stamp {ns} ns is not allowed (0..2^63-1 ns)")
            continue
        if ns <= ns_seen.get(topic, -1):
            issues.bad(where, f"stamp {ns} ns is not after the previous one ({ns_seen[topic]} ns): stamps must "
                              "increase along a topic")
            continue
        ns_seen[topic] = ns
        if topic == tp.image:
            frames.append(FrameRef(ns, path, where))
            images.messages.append((msg, types[topic]))
        elif topic == tp.imu:
            w = msg.angular_velocity
            values = [float(w.x), float(w.y), float(w.z)]
            if not np.all(np.isfinite(values)):
                issues.bad(where, f"angular_velocity {values} is not finite")
                continue
            rows["imu"].append((ns, values))
        elif topic == tp.gimbal:
            angles = _gimbal_angles(msg, topic)
            if isinstance(angles, str):
                issues.bad(where, angles)
                continue
            rows["gimbal"].append((ns, list(angles)))
        elif topic == tp.altimeter:
            rows["alt"].append((ns, [float(msg.point.z) if hasattr(msg, "point") else float(msg.data)]))
        elif topic == tp.command:
            rows["cmd"].append((ns, [float(msg.data)]))
        elif topic == tp.truth:
            p, q = msg.pose.position, msg.pose.orientation
            rows["truth"].append((ns, [p.x, p.y, p.z, q.w, q.x, q.y, q.z]))
        elif topic == "/truth/v_W":
            rows["v"].append((ns, [msg.vector.x, msg.vector.y, msg.vector.z]))
        elif topic == "/truth/bias_B":
            rows["b"].append((ns, [msg.vector.x, msg.vector.y, msg.vector.z]))
    if not rows["imu"]:
        raise DataError(f"{path}: topic '{tp.imu}' has no gyro messages (a bag needs at least one)")
    if not frames:
        raise DataError(f"{path}: topic '{tp.image}' has no frames (a bag needs at least one)")
    scenario = None
    if scenario_text:
        scenario = yaml_loader.load(scenario_text)
        if not isinstance(scenario, dict):
            raise DataError(f"{path}: topic '{bt.SCENARIO_TOPIC}' does not hold a scenario mapping")
    if calibration is None and info is None:
        raise DataError(f"{path}: topic '{tp.camera_info}' has no messages (a sensor_msgs/CameraInfo, or --calibration "
                        "FILE)")
    if landmarks is None and board_msg is None:
        raise DataError(f"{path}: topic '{tp.landmarks}' has no messages (a visualization_msgs/MarkerArray, or "
                        "--landmarks FILE)")
    if calibration is not None:
        camera = read_camera_yaml(Path(calibration), str(calibration))
    else:
        name = str(((scenario or {}).get("camera") or {}).get("profile", "camera_info"))
        rate = ((scenario or {}).get("camera") or {}).get("rate_hz")
        if not rate:
            rate = _profile_rate(name, frames)
        T_BS = np.eye(4)
        T_BS[:3, :3] = R_BC(0.0, 0.0)
        T_BS[:3, 3] = CAMERA_OFFSET_B
        camera = CameraCalibration(_profile_from_info(info, name, float(rate)), T_BS)
    if landmarks is not None:
        board = read_landmarks_yaml(Path(landmarks), str(landmarks), issues)
    else:
        board = _board_from_markers(board_msg, tp.landmarks, issues)
    images.shape = (camera.profile.height, camera.profile.width)
    truth = _truth_series(rows)
    return Dataset(root=path, camera=camera, board=board, frames=frames, imu=_series(rows["imu"], 3),
                   gimbal=_series(rows["gimbal"], 2) if rows["gimbal"] else None,
                   altimeter=_series(rows["alt"], 1) if rows["alt"] else None, truth=truth, clock=clock,
                   commands=_series(rows["cmd"], 1) if rows["cmd"] else None, scenario=scenario,
                   issues=issues), images


def _profile_rate(name: str, frames: list[FrameRef]) -> float:
    """The frame rate: the named built-in profile's, else from the median frame interval."""
    from vision_hover.camera.profile import builtin_profile_names, load_profile

    if name in builtin_profile_names():
        return load_profile(name).rate_hz
    if len(frames) < 2:
        return 30.0
    return float(1e9 / np.median(np.diff([f.ns for f in frames])))


def _series(rows: list, width: int) -> Series:
    return Series(np.array([r[0] for r in rows], dtype=np.int64),
                  np.array([r[1] for r in rows], dtype=float).reshape(-1, width))


def _truth_series(rows: dict[str, list]) -> Series | None:
    if not rows["truth"]:
        return None
    ns = np.array([r[0] for r in rows["truth"]], dtype=np.int64)
    values = np.zeros((len(ns), 13))
    values[:, :7] = [r[1] for r in rows["truth"]]
    for key, col in (("v", 7), ("b", 10)):
        if rows[key]:
            got = dict(rows[key])
            values[:, col:col + 3] = [got.get(int(n), [0.0, 0.0, 0.0]) for n in ns]
    return Series(ns, values)


def read_processed_bag(info_path: Path, bag: Path) -> Dataset:
    """The bag a ``process`` output came from, read with the topics and files its
    ``process.json`` names (for ``vision-hover evaluate``)."""
    import json

    info = json.loads(info_path.read_text(encoding="utf-8")).get("bag") or {}
    topics = BagTopics(**info.get("topics", {}))
    calibration, landmarks = info.get("calibration"), info.get("landmarks")
    dataset, _ = read_bag(bag, topics, None if calibration is None else Path(calibration),
                          None if landmarks is None else Path(landmarks), skip_bad=True)
    return dataset
