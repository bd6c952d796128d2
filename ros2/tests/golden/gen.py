#!/usr/bin/env python3
"""Golden data for cairn-ros2, from implementations that are not ours.

    gen.py write DIR   writes the fixtures (the committed ones live next to this script)
    gen.py check DIR   checks what the Rust crate wrote into DIR (tests/rosbags.rs)

Sources:
- CDR bytes and RIHS01 type hashes: rosbags (its typestores for ROS 2 Jazzy and Kilted).
- GIDs: XXH3-128 from the xxhash package (the reference C implementation).
- Attachments: zenoh's own serializer (zenoh.ext.z_serialize of eclipse-zenoh), the
  serializer rmw_zenoh's zenoh-cpp calls into.

The sample messages below must stay identical to ros2/tests/support/samples.rs: the Rust tests
compare their encodings with these files byte for byte, so any drift fails them.
"""

import json
import math
import sys
from importlib.metadata import version
from pathlib import Path

import numpy as np
import xxhash
import zenoh
import zenoh.ext as zext
from rosbags.typesys import Stores, get_typestore

JAZZY = get_typestore(Stores.ROS2_JAZZY)
KILTED = get_typestore(Stores.ROS2_KILTED)
T = JAZZY.types

# Every type cairn-ros2 implements.
TYPE_NAMES = [
    "builtin_interfaces/msg/Duration",
    "builtin_interfaces/msg/Time",
    "geometry_msgs/msg/Point",
    "geometry_msgs/msg/Pose",
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PoseWithCovariance",
    "geometry_msgs/msg/Quaternion",
    "geometry_msgs/msg/Transform",
    "geometry_msgs/msg/TransformStamped",
    "geometry_msgs/msg/Twist",
    "geometry_msgs/msg/TwistStamped",
    "geometry_msgs/msg/TwistWithCovariance",
    "geometry_msgs/msg/Vector3",
    "nav_msgs/msg/MapMetaData",
    "nav_msgs/msg/OccupancyGrid",
    "nav_msgs/msg/Odometry",
    "sensor_msgs/msg/CompressedImage",
    "sensor_msgs/msg/LaserScan",
    "std_msgs/msg/ColorRGBA",
    "std_msgs/msg/Header",
    "tf2_msgs/msg/TFMessage",
    "visualization_msgs/msg/Marker",
    "visualization_msgs/msg/MarkerArray",
    "visualization_msgs/msg/MeshFile",
    "visualization_msgs/msg/UVCoordinate",
]


def m(name, **fields):
    return T[name](**fields)


def time(sec, nanosec):
    return m("builtin_interfaces/msg/Time", sec=sec, nanosec=nanosec)


def duration(sec, nanosec):
    return m("builtin_interfaces/msg/Duration", sec=sec, nanosec=nanosec)


def header(sec, nanosec, frame_id):
    return m("std_msgs/msg/Header", stamp=time(sec, nanosec), frame_id=frame_id)


def point(x, y, z):
    return m("geometry_msgs/msg/Point", x=x, y=y, z=z)


def vector3(x, y, z):
    return m("geometry_msgs/msg/Vector3", x=x, y=y, z=z)


def quaternion(x, y, z, w):
    return m("geometry_msgs/msg/Quaternion", x=x, y=y, z=z, w=w)


def pose(px, py, pz, qz, qw):
    return m(
        "geometry_msgs/msg/Pose", position=point(px, py, pz), orientation=quaternion(0.0, 0.0, qz, qw)
    )


def twist(vx, wz):
    return m("geometry_msgs/msg/Twist", linear=vector3(vx, 0.0, 0.0), angular=vector3(0.0, 0.0, wz))


def color(r, g, b, a):
    return m("std_msgs/msg/ColorRGBA", r=r, g=g, b=b, a=a)


def covariance(scale):
    return np.array([i * scale for i in range(36)], dtype=np.float64)


def transform_stamped(sec, parent, child, x, y, qz, qw):
    return m(
        "geometry_msgs/msg/TransformStamped",
        header=header(sec, 0, parent),
        child_frame_id=child,
        transform=m(
            "geometry_msgs/msg/Transform",
            translation=vector3(x, y, 0.0),
            rotation=quaternion(0.0, 0.0, qz, qw),
        ),
    )


def compressed_image(fmt, data):
    return m(
        "sensor_msgs/msg/CompressedImage",
        header=header(0, 0, ""),
        format=fmt,
        data=np.array(data, dtype=np.uint8),
    )


def mesh_file(filename, data):
    return m("visualization_msgs/msg/MeshFile", filename=filename, data=np.array(data, dtype=np.uint8))


def marker(ns, id_, type_, action, points, colors, text):
    return m(
        "visualization_msgs/msg/Marker",
        header=header(1700000000, 5, "map"),
        ns=ns,
        id=id_,
        type=type_,
        action=action,
        pose=pose(1.5, -2.25, 0.0, 0.0, 1.0),
        scale=vector3(0.05, 0.05, 0.05),
        color=color(0.0, 1.0, 0.5, 0.75),
        lifetime=duration(2, 500000000),
        frame_locked=False,
        points=points,
        colors=colors,
        texture_resource="",
        texture=compressed_image("", []),
        uv_coordinates=[],
        text=text,
        mesh_resource="",
        mesh_file=mesh_file("", []),
        mesh_use_embedded_materials=True,
    )


def samples():
    """(name, type name, message) of every golden sample."""
    q = (0.0, 0.0, 0.14943813247359922, 0.9887710779360422)
    return [
        ("time", "builtin_interfaces/msg/Time", time(1735689600, 123456789)),
        ("duration", "builtin_interfaces/msg/Duration", duration(-3, 500000000)),
        ("header", "std_msgs/msg/Header", header(1735689600, 5, "laser")),
        ("header_empty_frame", "std_msgs/msg/Header", header(0, 0, "")),
        ("color", "std_msgs/msg/ColorRGBA", color(0.1, 0.2, 0.3, 1.0)),
        ("point", "geometry_msgs/msg/Point", point(1.0, -2.5, 1e-9)),
        ("vector3", "geometry_msgs/msg/Vector3", vector3(0.25, 0.0, -7.0)),
        ("quaternion", "geometry_msgs/msg/Quaternion", quaternion(*q)),
        ("pose", "geometry_msgs/msg/Pose", pose(3.0, 4.0, 0.0, q[2], q[3])),
        (
            "pose_stamped",
            "geometry_msgs/msg/PoseStamped",
            m("geometry_msgs/msg/PoseStamped", header=header(12, 34, "map"), pose=pose(3.0, 4.0, 0.0, q[2], q[3])),
        ),
        ("twist", "geometry_msgs/msg/Twist", twist(0.26, -1.82)),
        (
            "twist_stamped",
            "geometry_msgs/msg/TwistStamped",
            m("geometry_msgs/msg/TwistStamped", header=header(7, 8, "base_link"), twist=twist(0.1, 0.2)),
        ),
        (
            "transform",
            "geometry_msgs/msg/Transform",
            m(
                "geometry_msgs/msg/Transform",
                translation=vector3(0.1, 0.0, 0.2),
                rotation=quaternion(*q),
            ),
        ),
        (
            "transform_stamped",
            "geometry_msgs/msg/TransformStamped",
            transform_stamped(99, "odom", "base_link", 1.0, 2.0, q[2], q[3]),
        ),
        (
            "pose_with_covariance",
            "geometry_msgs/msg/PoseWithCovariance",
            m("geometry_msgs/msg/PoseWithCovariance", pose=pose(1.0, 2.0, 3.0, 0.0, 1.0), covariance=covariance(0.01)),
        ),
        (
            "twist_with_covariance",
            "geometry_msgs/msg/TwistWithCovariance",
            m("geometry_msgs/msg/TwistWithCovariance", twist=twist(0.5, 0.1), covariance=covariance(-0.5)),
        ),
        (
            "odometry",
            "nav_msgs/msg/Odometry",
            m(
                "nav_msgs/msg/Odometry",
                header=header(1735689600, 999999999, "odom"),
                child_frame_id="base_footprint",
                pose=m(
                    "geometry_msgs/msg/PoseWithCovariance",
                    pose=pose(-1.25, 0.5, 0.0, q[2], q[3]),
                    covariance=covariance(0.001),
                ),
                twist=m("geometry_msgs/msg/TwistWithCovariance", twist=twist(0.22, 0.0), covariance=covariance(0.002)),
            ),
        ),
        (
            "map_meta_data",
            "nav_msgs/msg/MapMetaData",
            m(
                "nav_msgs/msg/MapMetaData",
                map_load_time=time(5, 6),
                resolution=0.05,
                width=3,
                height=2,
                origin=pose(-10.0, -10.0, 0.0, 0.0, 1.0),
            ),
        ),
        (
            "occupancy_grid",
            "nav_msgs/msg/OccupancyGrid",
            m(
                "nav_msgs/msg/OccupancyGrid",
                header=header(20, 0, "map"),
                info=m(
                    "nav_msgs/msg/MapMetaData",
                    map_load_time=time(5, 6),
                    resolution=0.05,
                    width=3,
                    height=2,
                    origin=pose(-10.0, -10.0, 0.0, 0.0, 1.0),
                ),
                data=np.array([-1, 0, 100, 50, -1, 0], dtype=np.int8),
            ),
        ),
        (
            "laser_scan",
            "sensor_msgs/msg/LaserScan",
            m(
                "sensor_msgs/msg/LaserScan",
                header=header(1735689600, 1000, "base_scan"),
                angle_min=-math.pi,
                angle_max=math.pi,
                angle_increment=math.pi / 2,
                time_increment=0.0005,
                scan_time=0.2,
                range_min=0.12,
                range_max=3.5,
                ranges=np.array([1.0, math.inf, math.nan, -math.inf, 0.5], dtype=np.float32),
                intensities=np.array([], dtype=np.float32),
            ),
        ),
        (
            "laser_scan_intensities",
            "sensor_msgs/msg/LaserScan",
            m(
                "sensor_msgs/msg/LaserScan",
                header=header(3, 4, "laser"),
                angle_min=-0.5,
                angle_max=0.5,
                angle_increment=0.5,
                time_increment=0.0,
                scan_time=0.1,
                range_min=0.0,
                range_max=30.0,
                ranges=np.array([2.0, 2.5, 3.0], dtype=np.float32),
                intensities=np.array([100.0, 0.0, 47.5], dtype=np.float32),
            ),
        ),
        ("compressed_image", "sensor_msgs/msg/CompressedImage", compressed_image("png", [137, 80, 78, 71, 13])),
        (
            "tf_message",
            "tf2_msgs/msg/TFMessage",
            m(
                "tf2_msgs/msg/TFMessage",
                transforms=[
                    transform_stamped(100, "map", "odom", 0.5, -0.5, 0.0, 1.0),
                    transform_stamped(100, "odom", "base_link", 1.0, 2.0, q[2], q[3]),
                ],
            ),
        ),
        ("tf_message_empty", "tf2_msgs/msg/TFMessage", m("tf2_msgs/msg/TFMessage", transforms=[])),
        ("uv_coordinate", "visualization_msgs/msg/UVCoordinate", m("visualization_msgs/msg/UVCoordinate", u=0.25, v=0.75)),
        ("mesh_file", "visualization_msgs/msg/MeshFile", mesh_file("a.stl", [1, 2, 3])),
        (
            "marker",
            "visualization_msgs/msg/Marker",
            marker(
                "frontiers",
                7,
                4,
                0,
                [point(0.0, 0.0, 0.0), point(1.0, 1.0, 0.0)],
                [color(1.0, 0.0, 0.0, 1.0), color(0.0, 0.0, 1.0, 1.0)],
                "",
            ),
        ),
        (
            "marker_array",
            "visualization_msgs/msg/MarkerArray",
            m(
                "visualization_msgs/msg/MarkerArray",
                markers=[
                    marker("goal", 0, 3, 3, [], [], ""),
                    marker("goal", 1, 9, 0, [], [], "robot 1"),
                ],
            ),
        ),
    ]


# Liveliness tokens written from docs/design.md's format, and their GIDs.
ZID = "aac3178e146ba6f1fc6e6a4085e77f21"
LASER_HASH = JAZZY.hash_rihs01("sensor_msgs/msg/LaserScan")
MAP_HASH = JAZZY.hash_rihs01("nav_msgs/msg/OccupancyGrid")
TOKENS = [
    {
        "kind": "NN", "domain_id": 0, "zid": ZID, "node_id": 0, "entity_id": 0,
        "enclave": "/", "namespace": "/robot1", "name": "cairn_agent",
        "key": f"@ros2_lv/0/{ZID}/0/0/NN/%/%robot1/cairn_agent",
    },
    {
        "kind": "MS", "domain_id": 0, "zid": ZID, "node_id": 0, "entity_id": 4,
        "enclave": "/", "namespace": "/robot1", "name": "cairn_agent",
        "topic": "/robot1/scan", "type": "sensor_msgs::msg::dds_::LaserScan_", "hash": LASER_HASH,
        "qos": "2::,5:,:,:,,",
        "key": f"@ros2_lv/0/{ZID}/0/4/MS/%/%robot1/cairn_agent/%robot1%scan/"
        f"sensor_msgs::msg::dds_::LaserScan_/{LASER_HASH}/2::,5:,:,:,,",
    },
    {
        "kind": "MP", "domain_id": 42, "zid": "1f", "node_id": 3, "entity_id": 17,
        "enclave": "/", "namespace": "/", "name": "cairn_agent",
        "topic": "/map", "type": "nav_msgs::msg::dds_::OccupancyGrid_", "hash": MAP_HASH,
        "qos": ":1:,1:,:,:,,",
        "key": f"@ros2_lv/42/1f/3/17/MP/%/%/cairn_agent/%map/"
        f"nav_msgs::msg::dds_::OccupancyGrid_/{MAP_HASH}/:1:,1:,:,:,,",
    },
]


def gid(key):
    h = xxhash.xxh3_128(key.encode()).intdigest()
    return ((h & (2**64 - 1)).to_bytes(8, "little") + (h >> 64).to_bytes(8, "little")).hex()


ATTACHMENTS = [
    (1, 1735689600123456789, bytes(range(16))),
    (-1, 0, bytes([0xFF] * 16)),
    (2**63 - 1, -(2**63), bytes.fromhex(gid(TOKENS[2]["key"]))),
]


def attachment(seq, ts, g):
    return zext.z_serialize((zext.Int64(seq), zext.Int64(ts), g)).to_bytes()


# Samples also written big-endian (CDR_BE, 00 00), which decoders must accept.
BIG_ENDIAN = ["odometry", "laser_scan", "marker"]


def write(out):
    out = Path(out)
    (out / "cdr" / "be").mkdir(parents=True, exist_ok=True)
    manifest = []
    for name, typename, msg in samples():
        (out / "cdr" / f"{name}.cdr").write_bytes(bytes(JAZZY.serialize_cdr(msg, typename)))
        manifest.append({"name": name, "type": typename})
        if name in BIG_ENDIAN:
            be = JAZZY.serialize_cdr(msg, typename, little_endian=False)
            (out / "cdr" / "be" / f"{name}.cdr").write_bytes(bytes(be))
    hashes = {
        n: {"jazzy": JAZZY.hash_rihs01(n), "kilted": KILTED.hash_rihs01(n)} for n in TYPE_NAMES
    }
    tokens = [dict(t, gid=gid(t["key"])) for t in TOKENS]
    attachments = [
        {"sequence_number": s, "source_timestamp": ts, "gid": g.hex(), "bytes": attachment(s, ts, g).hex()}
        for s, ts, g in ATTACHMENTS
    ]
    files = {
        "samples.json": manifest,
        "hashes.json": hashes,
        "tokens.json": tokens,
        "attachments.json": attachments,
        "versions.json": {p: version(p) for p in ["rosbags", "xxhash", "eclipse-zenoh", "numpy"]},
    }
    for fname, data in files.items():
        (out / fname).write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")


def same(a, b, path):
    """Deep equality of two rosbags messages, NaN equal to NaN, bit for bit."""
    if hasattr(a, "__msgtype__"):
        assert a.__msgtype__ == b.__msgtype__, path
        for f in a.__dataclass_fields__:
            if f != "__msgtype__":
                same(getattr(a, f), getattr(b, f), f"{path}.{f}")
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape, path
        assert a.tobytes() == b.tobytes(), path
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{path}[{i}]")
    elif isinstance(a, float):
        assert (math.isnan(a) and math.isnan(b)) or a == b, f"{path}: {a} != {b}"
    else:
        assert a == b, f"{path}: {a!r} != {b!r}"


def check(rust_dir):
    """Decodes with rosbags what the Rust crate encoded and compares with the samples."""
    rust_dir = Path(rust_dir)
    checked = 0
    for name, typename, msg in samples():
        data = (rust_dir / "cdr" / f"{name}.cdr").read_bytes()
        decoded = JAZZY.deserialize_cdr(data, typename)
        # The sample as rosbags itself reads it back (float32 fields rounded), field by field.
        expected = JAZZY.deserialize_cdr(JAZZY.serialize_cdr(msg, typename), typename)
        same(expected, decoded, name)
        assert bytes(JAZZY.serialize_cdr(decoded, typename)) == data, f"{name}: re-encoding differs"
        checked += 1
    rust_hashes = json.loads((rust_dir / "hashes.json").read_text())
    assert sorted(rust_hashes) == sorted(TYPE_NAMES), "type lists differ"
    for n, h in rust_hashes.items():
        assert h == JAZZY.hash_rihs01(n) == KILTED.hash_rihs01(n), f"{n}: {h}"
    for t in json.loads((rust_dir / "tokens.json").read_text()):
        assert t["gid"] == gid(t["key"]), t["key"]
    for a in json.loads((rust_dir / "attachments.json").read_text()):
        g = bytes.fromhex(a["gid"])
        assert bytes.fromhex(a["bytes"]) == attachment(a["sequence_number"], a["source_timestamp"], g)
        seq, ts, g2 = zext.z_deserialize(tuple[zext.Int64, zext.Int64, bytes], zenoh.ZBytes(bytes.fromhex(a["bytes"])))
        assert (int(seq), int(ts), g2) == (a["sequence_number"], a["source_timestamp"], g)
    print(f"rosbags {version('rosbags')}: {checked} Rust encodings decoded and re-encoded identically; "
          f"{len(rust_hashes)} type hashes, tokens and attachments agree")


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] not in ("write", "check"):
        sys.exit(__doc__)
    {"write": write, "check": check}[sys.argv[1]](sys.argv[2])
