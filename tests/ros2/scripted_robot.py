#!/usr/bin/env python3
"""A ROS 2 robot on rmw_zenoh built only from rosbags, numpy, xxhash and zenoh's Python package:
none of Cairn's code. It stands in for a TurtleBot-class robot to test `cairn-agent --ros2`
(tests/tests/ros2_robot.rs):

- a unicycle in a world made from a map file (nav2 YAML + PGM), that stops rather than enter
  an occupied cell, obeying `<ns>/cmd_vel` (geometry_msgs/msg/Twist; stops 0.5 s after the last);
- publishes `<ns>/odom` (20 Hz) and `<ns>/scan` (10 Hz, 360 beams, 10 m, sensor-data QoS),
  `<ns>/tf` map -> odom (the robot's start: what AMCL would publish) and odom -> base_link, and
  `<ns>/tf_static` base_link -> base_scan (transient local, through zenoh-ext's advanced
  publisher as rmw_zenoh declares it);
- each publication carries rmw_zenoh's attachment (sequence number, source timestamp, GID),
  each entity a liveliness token, so `ros2 topic list` would show them;
- listens to `<ns>/map` (nav_msgs/msg/OccupancyGrid) and, at the end, compares the last map it
  received with the world: coverage (share of the world's free cells reachable from the start
  that the map knows) and agreement (share of the map's known cells whose free/occupied
  value matches the world). Prints one JSON line and writes it to --out.

Formats as rmw_zenoh 0.2.4+ (Jazzy) and Kilted: key `<domain>/<topic>/<dds type>/<RIHS01 hash>`,
tokens `@ros2_lv/<domain>/<zid>/<node id>/<entity id>/<kind>/<enclave>/<namespace>/<node>
[/<topic>/<type>/<hash>/<qos>]` with `/` mangled to `%`, GID = XXH3-128 of the token key,
attachment = zenoh-serialized (int64 seq, int64 timestamp ns, 16-byte GID).
"""

import argparse
import json
import math
import sys
import threading
import time
from collections import deque
from pathlib import Path

import numpy as np
import xxhash
import zenoh
import zenoh.ext as zext
from rosbags.typesys import Stores, get_typestore

TS = get_typestore(Stores.ROS2_JAZZY)
T = TS.types

QOS_SENSOR = "2::,5:,:,:,,"
QOS_DEFAULT = "::,10:,:,:,,"
QOS_TF = "::,100:,:,:,,"
QOS_LATCHED = ":1:,1:,:,:,,"


def mangle(name):
    return name.replace("/", "%")


def dds(typename):
    pkg, _, name = typename.split("/")
    return f"{pkg}::msg::dds_::{name}_"


class Node:
    """A ROS 2 node as rmw_zenoh declares one."""

    def __init__(self, session, domain, namespace, name):
        self.s, self.domain, self.ns, self.name = session, domain, namespace, name
        self.zid = str(session.info.zid())
        self.next_id = 1
        self.tokens = []
        self.keep = []
        self.tokens.append(self.s.liveliness().declare_token(
            f"@ros2_lv/{domain}/{self.zid}/0/0/NN/%/{mangle(namespace)}/{name}"))

    def _entity(self, kind, topic, typename, qos):
        eid = self.next_id
        self.next_id += 1
        h = TS.hash_rihs01(typename)
        token = (f"@ros2_lv/{self.domain}/{self.zid}/0/{eid}/{kind}/%/{mangle(self.ns)}/"
                 f"{self.name}/{mangle(topic)}/{dds(typename)}/{h}/{qos}")
        self.tokens.append(self.s.liveliness().declare_token(token))
        key = f"{self.domain}/{topic.strip('/')}/{dds(typename)}/{h}"
        return key, token

    def publisher(self, topic, typename, qos):
        key, token = self._entity("MP", topic, typename, qos)
        if qos == QOS_LATCHED:
            # As rmw_zenoh declares a reliable transient-local publisher.
            pub = zext.declare_advanced_publisher(
                self.s, key, cache=zext.CacheConfig(max_samples=1), publisher_detection=True,
                sample_miss_detection=zext.MissDetectionConfig(sporadic_heartbeat=0.5))
        else:
            pub = self.s.declare_publisher(key)
        return Publisher(pub, token, typename)

    def subscribe(self, topic, typename, qos, callback):
        key, _ = self._entity("MS", topic, typename, qos)

        def on_sample(sample):
            try:
                msg = TS.deserialize_cdr(bytes(sample.payload.to_bytes()), typename)
            except Exception as e:  # a broken sample is counted, never fatal
                print(f"scripted_robot: undecodable {topic}: {e}", file=sys.stderr)
                return
            att = sample.attachment
            callback(msg, None if att is None else bytes(att.to_bytes()))

        self.keep.append(self.s.declare_subscriber(key, on_sample))


class Publisher:
    def __init__(self, pub, token, typename):
        self.pub, self.typename, self.seq = pub, typename, 0
        h = xxhash.xxh3_128(token.encode()).intdigest()
        self.gid = (h & (2**64 - 1)).to_bytes(8, "little") + (h >> 64).to_bytes(8, "little")

    def put(self, msg):
        self.seq += 1
        att = zext.z_serialize((zext.Int64(self.seq), zext.Int64(time.time_ns()), self.gid))
        self.pub.put(bytes(TS.serialize_cdr(msg, self.typename)), attachment=att)


def stamp(t):
    sec = int(t)
    return T["builtin_interfaces/msg/Time"](sec=sec, nanosec=int((t - sec) * 1e9))


def header(t, frame):
    return T["std_msgs/msg/Header"](stamp=stamp(t), frame_id=frame)


def quat(yaw):
    return T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def transform(t, parent, child, x, y, yaw):
    return T["geometry_msgs/msg/TransformStamped"](
        header=header(t, parent), child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0), rotation=quat(yaw)))


class World:
    """The map file as truth: 0 free, 1 occupied, 2 unknown (a wall to the laser and the robot)."""

    def __init__(self, yaml_path):
        meta = {}
        for line in Path(yaml_path).read_text().splitlines():
            if ":" in line:
                k, v = line.split(":", 1)
                meta[k.strip()] = v.strip()
        self.res = float(meta["resolution"])
        ox, oy = [float(v) for v in meta["origin"].strip("[]").split(",")[:2]]
        self.origin = (ox, oy)
        img = Path(yaml_path).parent / meta["image"]
        if not img.is_file():
            # Maps saved elsewhere name an absolute image path; the file sits beside the YAML.
            img = Path(yaml_path).parent / Path(meta["image"]).name
        data = img.read_bytes()
        fields, pos = [], 0
        while len(fields) < 4:  # P5, width, height, maxval; comments skipped
            while data[pos:pos + 1].isspace():
                pos += 1
            if data[pos:pos + 1] == b"#":
                pos = data.index(b"\n", pos) + 1
                continue
            end = pos
            while not data[end:end + 1].isspace():
                end += 1
            fields.append(data[pos:end])
            pos = end
        w, h, maxval = int(fields[1]), int(fields[2]), int(fields[3])
        px = np.frombuffer(data[pos + 1:pos + 1 + w * h], dtype=np.uint8).reshape(h, w)
        px = np.flipud(px).astype(float)  # row 0 = bottom, as the map's origin is its lower left
        occ = (maxval - px) / maxval if meta.get("negate", "0") == "0" else px / maxval
        self.grid = np.full((h, w), 2, dtype=np.uint8)
        self.grid[occ > float(meta["occupied_thresh"])] = 1
        self.grid[occ < float(meta["free_thresh"])] = 0
        self.h, self.w = h, w

    def cell(self, x, y):
        return (int(math.floor((x - self.origin[0]) / self.res)),
                int(math.floor((y - self.origin[1]) / self.res)))

    def blocked(self, x, y, radius):
        cx, cy = self.cell(x, y)
        r = int(math.ceil(radius / self.res))
        x0, x1, y0, y1 = max(cx - r, 0), min(cx + r + 1, self.w), max(cy - r, 0), min(cy + r + 1, self.h)
        if x0 >= x1 or y0 >= y1:
            return True
        ys, xs = np.mgrid[y0:y1, x0:x1]
        near = (((xs + 0.5) * self.res + self.origin[0] - x) ** 2
                + ((ys + 0.5) * self.res + self.origin[1] - y) ** 2) <= radius ** 2
        return bool((self.grid[y0:y1, x0:x1][near] != 0).any())

    def scan(self, x, y, yaw, angles, rmax):
        steps = np.arange(0.0, rmax, self.res * 0.5)
        a = yaw + angles
        xs = x + np.outer(np.cos(a), steps)
        ys = y + np.outer(np.sin(a), steps)
        cx = np.floor((xs - self.origin[0]) / self.res).astype(int)
        cy = np.floor((ys - self.origin[1]) / self.res).astype(int)
        outside = (cx < 0) | (cy < 0) | (cx >= self.w) | (cy >= self.h)
        hit = outside.copy()
        inside = ~outside
        hit[inside] = self.grid[cy[inside], cx[inside]] != 0
        first = np.where(hit.any(axis=1), hit.argmax(axis=1), -1)
        ranges = np.where(first >= 0, steps[np.maximum(first, 0)], np.inf)
        return ranges.astype(np.float32)

    def reachable(self, start):
        """Free cells 4-connected to the start cell."""
        seen = np.zeros_like(self.grid, dtype=bool)
        sx, sy = self.cell(*start)
        q = deque([(sx, sy)])
        seen[sy, sx] = True
        while q:
            x, y = q.popleft()
            for nx, ny in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
                if 0 <= nx < self.w and 0 <= ny < self.h and not seen[ny, nx] and self.grid[ny, nx] == 0:
                    seen[ny, nx] = True
                    q.append((nx, ny))
        return seen

    def default_start(self, clearance):
        """The free cell nearest the map's centre with `clearance` metres to anything else."""
        c = ((self.w * self.res) / 2 + self.origin[0], (self.h * self.res) / 2 + self.origin[1])
        best = None
        for cy in range(0, self.h, 2):
            for cx in range(0, self.w, 2):
                if self.grid[cy, cx] != 0:
                    continue
                x, y = (cx + 0.5) * self.res + self.origin[0], (cy + 0.5) * self.res + self.origin[1]
                d = (x - c[0]) ** 2 + (y - c[1]) ** 2
                if (best is None or d < best[0]) and not self.blocked(x, y, clearance):
                    best = (d, x, y)
        return best[1], best[2]


def graph(session, domain, ns, gids):
    """What `ros2 node list` and `ros2 topic list -v` would see of the agent: its liveliness
    tokens, parsed as rmw_zenoh's graph cache parses them, and whether the GID in its cmd_vel
    attachments is the one its cmd_vel publisher token names (XXH3-128 of the token key)."""
    tokens = [str(r.ok.key_expr) for r in session.liveliness().get(f"@ros2_lv/{domain}/**", timeout=5.0)
              if r.ok is not None]
    mine = [t.split("/") for t in tokens if f"/{mangle(ns)}/cairn_agent" in t]
    nodes = [t for t in mine if t[5] == "NN"]
    entities = {}
    for t in mine:
        if t[5] in ("MP", "MS") and len(t) >= 13:
            entities[(t[5], t[9].replace("%", "/"), t[10], t[11])] = "/".join(t)
    want = {
        ("MP", f"{ns}/cmd_vel", "geometry_msgs/msg/Twist"),
        ("MP", f"{ns}/map", "nav_msgs/msg/OccupancyGrid"),
        ("MS", f"{ns}/scan", "sensor_msgs/msg/LaserScan"),
        ("MS", f"{ns}/odom", "nav_msgs/msg/Odometry"),
    }
    missing = [f"{k} {topic} {ty}" for k, topic, ty in sorted(want)
               if (k, topic, dds(ty), TS.hash_rihs01(ty)) not in entities]
    cmd_key = entities.get(("MP", f"{ns}/cmd_vel", dds("geometry_msgs/msg/Twist"),
                            TS.hash_rihs01("geometry_msgs/msg/Twist")))
    gid_ok = False
    if cmd_key is not None:
        h = xxhash.xxh3_128(cmd_key.encode()).intdigest()
        gid = ((h & (2**64 - 1)).to_bytes(8, "little") + (h >> 64).to_bytes(8, "little")).hex()
        gid_ok = gids["cmd_vel"] == {gid}
    return dict(agent_nodes=len(nodes), missing_entities=missing, cmd_gid_matches_token=gid_ok,
                bad_attachments=gids["bad_attachments"], cmd_seq_gaps=gids["seq_gaps"])


def judge(world, grid_msg, reach):
    """Coverage and agreement of a received OccupancyGrid against the world."""
    info = grid_msg.info
    data = np.asarray(grid_msg.data, dtype=np.int8).reshape(info.height, info.width)
    res, ox, oy = info.resolution, info.origin.position.x, info.origin.position.y
    ys, xs = np.nonzero(data >= 0)
    wx = ((xs + 0.5) * res + ox - world.origin[0]) / world.res
    wy = ((ys + 0.5) * res + oy - world.origin[1]) / world.res
    wx, wy = np.floor(wx).astype(int), np.floor(wy).astype(int)
    inside = (wx >= 0) & (wy >= 0) & (wx < world.w) & (wy < world.h)
    truth = np.full(len(xs), 2, dtype=np.uint8)
    truth[inside] = world.grid[wy[inside], wx[inside]]
    said = np.where(data[ys, xs] >= 50, 1, 0)
    judged = truth != 2
    agree = float((said[judged] == truth[judged]).mean()) if judged.any() else 0.0
    wrong = said[judged] != truth[judged]
    print(f"judged {judged.sum()}: said occupied where free {int((wrong & (said[judged] == 1)).sum())}, "
          f"said free where occupied {int((wrong & (said[judged] == 0)).sum())}", file=sys.stderr)
    # Coverage: a reachable world cell counts as mapped when the map knows the cell at its centre.
    known = np.zeros_like(reach)
    gx = np.floor(((np.arange(world.w) + 0.5) * world.res + world.origin[0] - ox) / res).astype(int)
    gy = np.floor(((np.arange(world.h) + 0.5) * world.res + world.origin[1] - oy) / res).astype(int)
    okx, oky = (gx >= 0) & (gx < info.width), (gy >= 0) & (gy < info.height)
    sub = data[np.ix_(np.clip(gy, 0, info.height - 1), np.clip(gx, 0, info.width - 1))] >= 0
    known = sub & oky[:, None] & okx[None, :]
    coverage = float((known & reach).sum() / reach.sum())
    return coverage, agree, int(judged.sum())


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--connect", required=True, help="zenoh endpoint, e.g. tcp/127.0.0.1:7447")
    ap.add_argument("--map", required=True, help="nav2 map YAML")
    ap.add_argument("--namespace", default="/robot0")
    ap.add_argument("--domain", type=int, default=0)
    ap.add_argument("--start", type=float, nargs=3, metavar=("X", "Y", "YAW"))
    ap.add_argument("--duration", type=float, default=240.0, help="wall seconds at most")
    ap.add_argument("--stop-at", type=float, default=0.97, help="end early at this coverage")
    ap.add_argument("--radius", type=float, default=0.18, help="collision radius, m")
    ap.add_argument("--mount", type=float, default=-0.05,
                    help="the laser's x in base_link, m (published on /tf_static)")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()

    world = World(args.map)
    if args.start:
        sx, sy, syaw = args.start
    else:
        sx, sy = world.default_start(0.5)
        syaw = 0.0
    reach = world.reachable((sx, sy))

    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([args.connect]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/gossip/enabled", "false")
    # rmw_zenoh's default session config stamps every sample.
    conf.insert_json5("timestamping/enabled", "{router: true, peer: true, client: true}")
    session = zenoh.open(conf)
    ns = args.namespace
    node = Node(session, args.domain, ns, "scripted_robot")
    pub_odom = node.publisher(f"{ns}/odom", "nav_msgs/msg/Odometry", QOS_SENSOR)
    pub_scan = node.publisher(f"{ns}/scan", "sensor_msgs/msg/LaserScan", QOS_SENSOR)
    # tf in the robot's namespace, as Nav2's multi-robot bringup remaps it.
    pub_tf = node.publisher(f"{ns}/tf", "tf2_msgs/msg/TFMessage", QOS_TF)
    pub_static = node.publisher(f"{ns}/tf_static", "tf2_msgs/msg/TFMessage", QOS_LATCHED)

    lock = threading.Lock()
    cmd = {"v": 0.0, "w": 0.0, "at": 0.0, "count": 0}
    maps = {"last": None, "count": 0}

    gids = {"cmd_vel": set(), "bad_attachments": 0, "last_seq": 0, "seq_gaps": 0}

    def on_cmd(msg, att):
        with lock:
            cmd.update(v=float(msg.linear.x), w=float(msg.angular.z), at=time.monotonic(),
                       count=cmd["count"] + 1)
            # rmw_zenoh's attachment: (int64 sequence number, int64 source timestamp, 16-byte GID).
            try:
                seq, ts, gid = zext.z_deserialize(tuple[zext.Int64, zext.Int64, bytes], zenoh.ZBytes(att))
                gids["cmd_vel"].add(bytes(gid).hex())
                if gids["last_seq"] and seq != gids["last_seq"] + 1:
                    gids["seq_gaps"] += 1
                gids["last_seq"] = seq
            except Exception:
                gids["bad_attachments"] += 1

    def on_map(msg, _att):
        with lock:
            maps["last"], maps["count"] = msg, maps["count"] + 1

    node.subscribe(f"{ns}/cmd_vel", "geometry_msgs/msg/Twist", QOS_DEFAULT, on_cmd)
    node.subscribe(f"{ns}/map", "nav_msgs/msg/OccupancyGrid", QOS_LATCHED, on_map)

    # The laser sits 5 cm behind the body origin, as on a TurtleBot3 (its /tf_static says so).
    mount = args.mount
    pub_static.put(T["tf2_msgs/msg/TFMessage"](
        transforms=[transform(time.time(), "base_link", "base_scan", mount, 0.0, 0.0)]))

    n_beams, rmax = 360, 10.0
    angles = np.linspace(-math.pi, math.pi, n_beams, endpoint=False)
    x, y, yaw = 0.0, 0.0, 0.0  # in odom, which starts at the start pose in the map
    dt, k, collisions, driven = 0.05, 0, 0, 0.0
    t_start = time.monotonic()
    result = {}
    next_judge = t_start + 5.0
    while True:
        tick = time.monotonic()
        with lock:
            v, w = (cmd["v"], cmd["w"]) if tick - cmd["at"] < 0.5 else (0.0, 0.0)
        v, w = max(-0.5, min(0.5, v)), max(-2.0, min(2.0, w))
        nyaw = yaw + w * dt
        nx, ny = x + v * dt * math.cos(yaw), y + v * dt * math.sin(yaw)
        mx = sx + math.cos(syaw) * nx - math.sin(syaw) * ny
        my = sy + math.sin(syaw) * nx + math.cos(syaw) * ny
        if v != 0.0 and world.blocked(mx, my, args.radius):
            collisions += 1
            v = 0.0
        else:
            driven += abs(v) * dt
            x, y = nx, ny
        yaw = math.atan2(math.sin(nyaw), math.cos(nyaw))
        now = time.time()
        odom = T["nav_msgs/msg/Odometry"](
            header=header(now, "odom"), child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](
                pose=T["geometry_msgs/msg/Pose"](
                    position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0), orientation=quat(yaw)),
                covariance=np.zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](
                twist=T["geometry_msgs/msg/Twist"](
                    linear=T["geometry_msgs/msg/Vector3"](x=v, y=0.0, z=0.0),
                    angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=w)),
                covariance=np.zeros(36)))
        pub_odom.put(odom)
        if k % 2 == 0:
            myaw = syaw + yaw
            lx = sx + math.cos(syaw) * x - math.sin(syaw) * y + mount * math.cos(myaw)
            ly = sy + math.sin(syaw) * x + math.cos(syaw) * y + mount * math.sin(myaw)
            ranges = world.scan(lx, ly, myaw, angles, rmax)
            pub_scan.put(T["sensor_msgs/msg/LaserScan"](
                header=header(now, "base_scan"), angle_min=float(angles[0]),
                angle_max=float(angles[-1]), angle_increment=float(angles[1] - angles[0]),
                time_increment=0.0, scan_time=0.1, range_min=0.12, range_max=rmax,
                ranges=ranges, intensities=np.zeros(0, dtype=np.float32)))
            pub_tf.put(T["tf2_msgs/msg/TFMessage"](transforms=[
                transform(now, "map", "odom", sx, sy, syaw),
                transform(now, "odom", "base_link", x, y, yaw)]))
        k += 1
        elapsed = time.monotonic() - t_start
        if time.monotonic() >= next_judge or elapsed >= args.duration:
            next_judge = time.monotonic() + 5.0
            with lock:
                last, n_maps, n_cmds = maps["last"], maps["count"], cmd["count"]
            cov, agree, judged = judge(world, last, reach) if last is not None else (0.0, 0.0, 0)
            result = dict(coverage=cov, agreement=agree, judged_cells=judged, maps=n_maps,
                          commands=n_cmds, collisions=collisions, driven=driven,
                          elapsed=elapsed, start=[sx, sy, syaw])
            print(json.dumps(result), file=sys.stderr, flush=True)
            if cov >= args.stop_at or elapsed >= args.duration:
                break
        time.sleep(max(0.0, dt - (time.monotonic() - tick)))
    result.update(graph(session, args.domain, ns, gids))
    Path(args.out).write_text(json.dumps(result))
    print(json.dumps(result), flush=True)
    session.close()


if __name__ == "__main__":
    main()
