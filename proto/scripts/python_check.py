#!/usr/bin/env python3
"""Optional check (not part of the Rust test suite): a Python client decodes Cairn messages using
only the FileDescriptorSet that the Rust build produces; no protoc, no generated Python code.

    pip install protobuf
    cargo run -p cairn-proto --example dump_sample -- /tmp/cairn-proto-sample
    python3 proto/scripts/python_check.py /tmp/cairn-proto-sample

Exits non-zero if anything does not decode to the values the Rust example wrote.
"""
import math
import sys
from pathlib import Path

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory


def load_classes(descriptor_set: bytes):
    fds = descriptor_pb2.FileDescriptorSet.FromString(descriptor_set)
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:  # imports come first in the set, so each file's dependencies are present
        pool.Add(f)

    def cls(name):
        return message_factory.GetMessageClass(pool.FindMessageTypeByName(f"cairn.v1.{name}"))

    return cls


def main() -> int:
    d = Path(sys.argv[1] if len(sys.argv) > 1 else "/tmp/cairn-proto-sample")
    cls = load_classes((d / "cairn_v1.binpb").read_bytes())

    odom = cls("Odometry").FromString((d / "odometry.bin").read_bytes())
    assert odom.header.protocol_version == 1, odom
    assert odom.header.sender_id == 7 and odom.header.seq == 42 and odom.header.stamp == 12.5
    assert odom.robot == 7
    assert (odom.pose.x, odom.pose.y, odom.pose.yaw) == (1.25, -3.5, 0.75)
    assert (odom.v, odom.w) == (0.4, -0.2)
    assert not odom.HasField("covariance")

    scan = cls("LaserScan").FromString((d / "laser_scan.bin").read_bytes())
    r = list(scan.ranges)
    assert len(r) == 7 and r[0] == 1.0 and r[1] == math.inf and math.isnan(r[2])
    assert r[4] == -math.inf and scan.range_max == 12.0

    tile = cls("TileDelta").FromString((d / "tile_delta.bin").read_bytes())
    enc = tile.DESCRIPTOR.fields_by_name["encoding"].enum_type.values_by_number[tile.encoding].name
    assert tile.layer == 7 and (tile.tile_x, tile.tile_y) == (-1, 2) and tile.version == 5
    assert tile.geometry.tile_size == 4
    cells = []
    if enc == "CELL_ENCODING_I8_RLE":
        b = tile.cells
        for i in range(0, len(b), 2):
            q = b[i + 1] - 256 if b[i + 1] > 127 else b[i + 1]
            cells += [q] * b[i]
    else:
        cells = [q - 256 if q > 127 else q for q in tile.cells]
    assert cells == [0] * 8 + [-20] * 4 + [40, 40, 0, 0], cells

    # Python writes what Rust reads: re-encode and compare (same field order, same bytes).
    assert odom.SerializeToString() == (d / "odometry.bin").read_bytes()
    print(f"python protobuf decoded Odometry, LaserScan and TileDelta ({enc}) from the descriptor set: OK")
    return 0


if __name__ == "__main__":
    sys.exit(main())
