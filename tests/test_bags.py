"""A run out as MCAP, ROS 2 and ROS 1 bags and a Rerun recording, and bags in through ``process``
(issue 17): read back with the ``mcap`` reader (decoded by ``mcap-ros2-support``), with
``rosbags`` and with ``rerun``; processed back to the online estimates bit for bit; bad bags
refused with one line."""

from __future__ import annotations

import json
import shutil
from collections import Counter
from pathlib import Path
from typing import Any, cast

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from vision_hover.camera.profile import load_profile
from vision_hover.cli import main
from vision_hover.datasets import bag_topics as bt
from vision_hover.datasets.bag_read import BagTopics, read_bag
from vision_hover.datasets.bag_write import SensorTap, write_bag
from vision_hover.datasets.estimates import read_estimates
from vision_hover.datasets.layout import ns_of
from vision_hover.datasets.process import process_bag
from vision_hover.datasets.run_export import run_content
from vision_hover.episode.vision import run_vision_episode
from vision_hover.errors import DataError
from vision_hover.runner import prepare_scenario
from vision_hover.scenarios.vision import VisionScenario

OVERRIDES = ["camera.profile=ci", "duration=1.0", "initial.observer_attitude_error_deg=[3, -2, 4]"]
FILES = {"mcap": "run.mcap", "ros2": "run_ros2", "ros1": "run.bag"}


class _Frames:
    """Keeps each rendered frame as the episode delivers it."""

    def __init__(self) -> None:
        self.images: list[tuple[float, np.ndarray]] = []

    def on_frame(self, frame, encoders, output) -> None:
        self.images.append((frame.t, frame.image.copy()))


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    root = tmp_path_factory.mktemp("bags")
    config = cast(VisionScenario, prepare_scenario("hover", OVERRIDES, seed=3).config)
    tap, frames = SensorTap(), _Frames()
    log, _ = run_vision_episode(config, progress=False, sinks=[tap, frames])
    content = run_content(log, config, {"answer": 42.0}, tap)
    for fmt, name in FILES.items():
        write_bag(root / name, fmt, content)
    return {"root": root, "log": log, "config": config, "frames": frames.images, "content": content}


def _expected_counts(log) -> dict[str, int]:
    out = {bt.channel_topic(ch).name: len(log.get(name)[0]) for name, ch in log.channels.items() if name in log}
    return out


def test_mcap_reads_back_with_the_mcap_reader(flown):
    log, frames = flown["log"], flown["frames"]
    counts: Counter[str] = Counter()
    schemas: dict[str, str] = {}
    first: dict[str, Any] = {}  # decoded ROS messages: classes made from the schemas at read time
    stamps: dict[str, list[int]] = {}
    with open(flown["root"] / "run.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            counts[channel.topic] += 1
            assert schema is not None  # a ros2 profile: every channel has its schema
            schemas[channel.topic] = schema.name
            first.setdefault(channel.topic, decoded)
            stamps.setdefault(channel.topic, []).append(message.log_time)
            if channel.topic == bt.IMAGE_TOPIC and counts[channel.topic] == 2:
                t, rendered = frames[1]
                assert message.log_time == ns_of(t) == decoded.header.stamp.sec * 10**9 + decoded.header.stamp.nanosec
                image = np.frombuffer(bytes(decoded.data), np.uint8).reshape(decoded.height, decoded.width)
                assert decoded.encoding == "mono8" and np.array_equal(image, rendered)
    # every declared channel on its one topic, one message per sample, at the sample's stamp
    for topic, n in _expected_counts(log).items():
        assert counts[topic] == n, topic
    t_gyro = log.get("meas.gyro_B")[0]
    assert stamps[bt.IMU_TOPIC] == [ns_of(t) for t in t_gyro]
    assert counts[bt.IMAGE_TOPIC] == counts[bt.CAMERA_INFO_TOPIC] == len(frames) == len(log.get("meas.uv")[0])
    assert counts[bt.TF_TOPIC] == len(t_gyro) and counts[bt.TF_STATIC_TOPIC] == 1
    assert counts[bt.METRICS_TOPIC] == 1 and json.loads(first[bt.METRICS_TOPIC].data) == {"answer": 42.0}
    assert schemas[bt.IMU_TOPIC] == "sensor_msgs/msg/Imu"
    assert schemas["/est/R_WB"] == "geometry_msgs/msg/QuaternionStamped"
    assert first[bt.IMU_TOPIC].header.frame_id == "body" and first[bt.IMAGE_TOPIC].header.frame_id == "camera"
    assert [tr.child_frame_id for tr in first[bt.TF_TOPIC].transforms] == ["body", "body_est", "pan", "tilt"]
    assert {(tr.header.frame_id, tr.child_frame_id) for tr in first[bt.TF_STATIC_TOPIC].transforms} == {
        ("body", "gimbal_base"), ("tilt", "camera")}
    profile = load_profile("ci")
    info = first[bt.CAMERA_INFO_TOPIC]
    assert list(info.k) == [profile.fx, 0.0, profile.cx, 0.0, profile.fy, profile.cy, 0.0, 0.0, 1.0]
    assert (info.width, info.height, info.distortion_model) == (profile.width, profile.height, "plumb_bob")
    w = first[bt.IMU_TOPIC].angular_velocity
    assert [w.x, w.y, w.z] == log.get("meas.gyro_B")[1][0].tolist()  # float64 as it was, bit for bit
    assert len(first[bt.LANDMARKS_TOPIC].markers) == 4


@pytest.mark.parametrize("fmt", ["ros2", "ros1"])
def test_bags_read_back_with_rosbags(flown, fmt):
    log, frames = flown["log"], flown["frames"]
    with AnyReader([flown["root"] / FILES[fmt]]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        for topic, n in _expected_counts(log).items():
            assert counts[topic] == n, topic
        conns = [c for c in reader.connections if c.topic == bt.IMAGE_TOPIC]
        got: list[tuple[int, Any]] = [(ns, reader.deserialize(raw, c.msgtype))
                                      for c, ns, raw in reader.messages(connections=conns)]
    assert [ns for ns, _ in got] == [ns_of(t) for t, _ in frames]
    msg = got[-1][1]
    assert msg.header.frame_id == "camera" and msg.encoding == "mono8"
    assert np.array_equal(np.asarray(msg.data).reshape(msg.height, msg.width), frames[-1][1])


@pytest.mark.parametrize("fmt", ["mcap", "ros2", "ros1"])
def test_bag_processes_back_to_the_online_estimates_bit_for_bit(flown, fmt, tmp_path):
    out = tmp_path / "processed"
    result = process_bag(flown["root"] / FILES[fmt], out, progress=False, evaluate=False)
    log = flown["log"]
    assert result.summary["frames"] == len(flown["frames"]) and result.summary["scored"]
    est = read_estimates(out)
    t_log, R_log = log.get("est.R_WB")
    assert np.array_equal(est.t, t_log)
    assert np.array_equal(est.R_WB.reshape(-1, 9), R_log)
    assert np.array_equal(est.bias_B, log.get("est.bias_B")[1])
    _, uv_log = log.get("meas.uv")
    assert np.array_equal(np.nan_to_num(est.uv.reshape(-1, 8), nan=-1.0), np.nan_to_num(uv_log, nan=-1.0))


def test_rerun_recording_reads_back_with_the_expected_entities(flown, tmp_path):
    import rerun.chunk as rerun_chunk

    from vision_hover.datasets.rerun_write import write_rerun

    path = write_rerun(tmp_path / "run.rrd", flown["content"])
    store = rerun_chunk.RrdReader(path).store()
    rows: Counter[str] = Counter()
    timelines: set[str] = set()
    for chunk in store.stream():
        rows[chunk.entity_path] += chunk.num_rows
        timelines.update(chunk.timeline_names)
    n_gyro, n_frames = len(flown["log"].get("est.R_WB")[0]), len(flown["frames"])
    for entity in ("/world/truth/body", "/world/estimate/body", "/plots/attitude_error_deg", "/plots/cmd/thrust_N/0"):
        assert rows[entity] == n_gyro, entity
    for entity in ("/camera/image", "/camera/image/detections"):
        assert rows[entity] == n_frames, entity
    assert rows["/world/landmarks"] == 1 and rows["/camera/image/predicted"] > 0
    assert "sim_time" in timelines


def test_cli_run_mcap_export_and_process(tmp_path, capsys):
    run = tmp_path / "run"
    args = ["run", "hover", *[a for o in OVERRIDES for a in ("--set", o)], "--seed", "4", "--out", str(run),
            "--no-progress"]
    assert main([*args, "--mcap"]) == 0
    assert (run / "run.mcap").is_file()
    assert main(["export", str(run), "--format", "ros1"]) == 0 and (run / "run.bag").is_file()
    assert main(["export", str(run), "--format", "ros1"]) == 2  # refuses to overwrite
    assert "exists already" in capsys.readouterr().err
    out = tmp_path / "processed"
    assert main(["process", str(run / "run.mcap"), "--out", str(out), "--no-progress"]) == 0
    from vision_hover.signal_log import SignalLog

    log = SignalLog.load(run / "log.npz")
    est = read_estimates(out)
    assert np.array_equal(est.R_WB.reshape(-1, 9), log.get("est.R_WB")[1])
    assert (out / "metrics.json").is_file() and json.loads((out / "process.json").read_text())["bag"]
    from vision_hover.evaluation.inputs import load_evaluation_input

    assert len(load_evaluation_input(out).t) == len(log.get("est.R_WB")[0])  # evaluate reads the bag again
    # export from log.npz alone: no images, and the bag says so by having no image topic
    bag = run / "run.bag"
    with AnyReader([bag]) as reader:
        assert bt.IMAGE_TOPIC not in {c.topic for c in reader.connections}


# -- bad bags ---------------------------------------------------------------------------------

def _one_line(capsys, *args: str) -> str:
    assert main(["process", *args, "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_bad_bags_get_one_line(flown, tmp_path, capsys):
    root = flown["root"]
    out = str(tmp_path / "o")
    line = _one_line(capsys, str(root / "run.mcap"), "--out", out, "--image-topic", "/cam/nope")
    assert "/cam/nope" in line and "--image-topic" in line and "/camera/image_raw" in line
    line = _one_line(capsys, str(root / "run.mcap"), "--out", out, "--imu-topic", "/truth/pose")
    assert "'/truth/pose' has type geometry_msgs/msg/PoseStamped; allowed: sensor_msgs/msg/Imu" in line
    line = _one_line(capsys, str(tmp_path / "nothing.mcap"), "--out", out)
    assert "nothing.mcap" in line and "ROS 1 .bag" in line
    line = _one_line(capsys, str(tmp_path), "--out", out, "--imu-topic", "/imu0")
    assert "--imu-topic: for a bag only" in line
    line = _one_line(capsys, str(root / "run.mcap"), "--out", out, "--landmarks", str(tmp_path / "none.yaml"))
    assert "none.yaml" in line and "missing" in line
    truncated = tmp_path / "truncated.mcap"
    data = (root / "run.mcap").read_bytes()
    truncated.write_bytes(data[: len(data) // 2])
    line = _one_line(capsys, str(truncated), "--out", out)
    assert "truncated.mcap" in line and "truncated" in line.split("truncated.mcap", 1)[1]
    assert not (tmp_path / "o").exists()


def _rewritten(src: Path, dst: Path, change) -> Path:
    """A ROS 2 bag copied from ``src`` with each message passed through ``change(topic, k, msg)``."""
    from rosbags.rosbag2 import Writer

    ts = bt.TYPESTORE
    with AnyReader([src]) as reader, Writer(dst, version=9) as writer:
        conns = {}
        counts: Counter[str] = Counter()
        for c, ns, raw in reader.messages():
            msg = reader.deserialize(raw, c.msgtype)
            msgtype = c.msgtype
            msg = change(c.topic, counts[c.topic], msg)
            counts[c.topic] += 1
            if c.topic not in conns:
                conns[c.topic] = writer.add_connection(c.topic, msgtype, typestore=ts)
            writer.write(conns[c.topic], ns, ts.serialize_cdr(msg, msgtype))
    return dst


def test_unhandled_encoding_and_out_of_order_stamps(flown, tmp_path):
    src = flown["root"] / "run_ros2"

    def encoding(topic, k, msg):
        if topic == bt.IMAGE_TOPIC and k == 3:
            msg.encoding = "32FC1"
        return msg

    bag = _rewritten(src, tmp_path / "enc", encoding)
    with pytest.raises(DataError, match=r"topic '/camera/image_raw' message 3: image encoding '32FC1' is not "
                                        r"handled \(allowed: mono8"):
        process_bag(bag, tmp_path / "o1", progress=False, evaluate=False)
    result = process_bag(bag, tmp_path / "o2", skip_bad=True, progress=False, evaluate=False)
    assert result.summary["frames"] == len(flown["frames"]) - 1 and len(result.summary["skipped"]) == 1

    def backwards(topic, k, msg):
        if topic == bt.IMU_TOPIC and k == 5:
            msg.header.stamp = bt.stamp(0)
        return msg

    bag = _rewritten(src, tmp_path / "order", backwards)
    with pytest.raises(DataError, match=r"topic '/imu' message 5: stamp 0 ns is not after the previous one"):
        read_bag(bag)
    dataset, _ = read_bag(bag, BagTopics(), skip_bad=True)
    assert len(dataset.imu) == len(flown["log"].get("meas.gyro_B")[0]) - 1
    assert len(dataset.issues.skipped) == 1


def test_external_files_replace_the_bag_calibration_and_board(flown, tmp_path):
    """--calibration / --landmarks: a bag without CameraInfo and MarkerArray, with the EuRoC files."""
    from vision_hover.datasets.calibration import write_camera_yaml, write_landmarks_yaml
    from vision_hover.datasets.writer import camera_T_BS
    from vision_hover.scenarios.vision import landmark_board

    src = flown["root"] / "run.mcap"
    dataset, _ = read_bag(src)
    cal, marks = tmp_path / "sensor.yaml", tmp_path / "landmarks.yaml"
    write_camera_yaml(cal, dataset.camera.profile, dataset.camera.profile.rate_hz, camera_T_BS(), "test")
    write_landmarks_yaml(marks, landmark_board(flown["config"]))
    with pytest.raises(DataError, match="no camera calibration"):
        read_bag(src, BagTopics(camera_info="/none"))
    other, _ = read_bag(src, BagTopics(camera_info="/none", landmarks="/none"), cal, marks)
    assert other.camera.profile == dataset.camera.profile
    assert np.array_equal(other.board.points_W, dataset.board.points_W)
    shutil.rmtree(tmp_path, ignore_errors=True)


def test_docs_topic_table_is_generated_from_the_declarations():
    from vision_hover.episode import topic_table

    text = (Path(__file__).resolve().parents[1] / "docs" / "outputs.md").read_text()
    inside = text.split(topic_table.BEGIN + "\n", 1)[1].split(topic_table.END, 1)[0]
    assert inside == topic_table.render(), (
        "docs/outputs.md's topic table is stale: python -m vision_hover.episode.topic_table")


def test_a_ros2_bag_with_mcap_storage_processes_back_bit_for_bit(flown, tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer

    ts = bt.TYPESTORE
    dst = tmp_path / "mcap_storage"
    with AnyReader([flown["root"] / "run_ros2"]) as reader, \
            Writer(dst, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {c.topic: writer.add_connection(c.topic, c.msgtype, typestore=ts) for c in reader.connections}
        for c, ns, raw in reader.messages():
            writer.write(conns[c.topic], ns, raw)
    assert (dst / "metadata.yaml").is_file() and list(dst.glob("*.mcap"))
    process_bag(dst, tmp_path / "o", progress=False, evaluate=False)
    assert np.array_equal(read_estimates(tmp_path / "o").R_WB.reshape(-1, 9), flown["log"].get("est.R_WB")[1])


def test_process_channels_are_the_episode_declarations():
    from vision_hover.datasets.run_export import PROCESS_CHANNELS
    from vision_hover.episode.vision_channels import VISION_CHANNELS

    declared = {c.name: c for c in VISION_CHANNELS}
    assert all(declared[c.name] == c for c in PROCESS_CHANNELS)


def test_process_outputs_as_mcap_and_rerun(flown, tmp_path):
    import rerun.chunk as rerun_chunk

    from vision_hover.datasets.estimates import quat_xyzw

    out = tmp_path / "p"
    result = process_bag(flown["root"] / "run.bag", out, progress=False, evaluate=False, exports=("mcap", "rerun"))
    assert any(line.startswith("mcap: ") for line in result.lines)
    log = flown["log"]
    counts: Counter[str] = Counter()
    first: dict[str, Any] = {}
    with open(out / "process.mcap", "rb") as f:
        for _, channel, _, decoded in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            counts[channel.topic] += 1
            first.setdefault(channel.topic, decoded)
    n_gyro = len(log.get("est.R_WB")[0])
    for topic in ("/est/R_WB", bt.TRUTH_POSE_TOPIC, bt.EST_POSE_TOPIC, bt.IMU_TOPIC):
        assert counts[topic] == n_gyro, topic
    assert counts[bt.CAMERA_INFO_TOPIC] == len(flown["frames"]) and counts[bt.DETECTIONS_TOPIC] > 0
    q = first["/est/R_WB"].quaternion
    assert (q.x, q.y, q.z, q.w) == quat_xyzw(log.get("est.R_WB")[1][0])
    rows: Counter[str] = Counter()
    for chunk in rerun_chunk.RrdReader(out / "process.rrd").store().stream():
        rows[chunk.entity_path] += chunk.num_rows
    assert rows["/world/estimate/body"] == rows["/plots/attitude_error_deg"] == n_gyro
