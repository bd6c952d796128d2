//! The validation rules of every message (the `.proto` comments state them; this enforces them).

use std::f64::consts::{PI, TAU};

use crate::codec::{WireMessage, check_version};
use crate::limits::*;
use crate::v1::*;
use crate::{MessageKind, ProtoError, cells};

/// Validation context: the kind being checked, so errors name it.
#[derive(Clone, Copy)]
struct V(MessageKind);

type R<T = ()> = Result<T, ProtoError>;

impl V {
    fn finite(self, field: &'static str, x: f64) -> R {
        if x.is_finite() {
            Ok(())
        } else {
            Err(ProtoError::NonFinite {
                kind: self.0,
                field,
            })
        }
    }

    fn out_of_range(self, field: &'static str) -> ProtoError {
        ProtoError::OutOfRange {
            kind: self.0,
            field,
        }
    }

    /// Finite and within `[lo, hi]`.
    fn within(self, field: &'static str, x: f64, lo: f64, hi: f64) -> R {
        self.finite(field, x)?;
        if (lo..=hi).contains(&x) {
            Ok(())
        } else {
            Err(self.out_of_range(field))
        }
    }

    fn id(self, field: &'static str, id: u32) -> R {
        if id <= MAX_ID {
            Ok(())
        } else {
            Err(self.out_of_range(field))
        }
    }

    fn required<'a, T>(self, field: &'static str, value: &'a Option<T>) -> R<&'a T> {
        value.as_ref().ok_or(ProtoError::MissingField {
            kind: self.0,
            field,
        })
    }

    /// A known, non-zero enum value (0 is every enum's "unspecified").
    fn enumeration<E: TryFrom<i32>>(self, field: &'static str, value: i32) -> R<E> {
        if value == 0 {
            return Err(ProtoError::MissingField {
                kind: self.0,
                field,
            });
        }
        E::try_from(value).map_err(|_| ProtoError::UnknownEnum {
            kind: self.0,
            field,
            value,
        })
    }

    fn at_most(self, field: &'static str, len: usize, max: usize) -> R {
        if len <= max {
            Ok(())
        } else {
            Err(ProtoError::TooMany {
                kind: self.0,
                field,
                len,
                max,
            })
        }
    }

    fn inconsistent(self, field: &'static str, detail: &'static str) -> ProtoError {
        ProtoError::Inconsistent {
            kind: self.0,
            field,
            detail,
        }
    }

    fn header(self, header: &Option<Header>) -> R {
        // A missing header reads as version 0, the same answer `probe` gives.
        let h = header.as_ref().map_or(&DEFAULT_HEADER, |h| h);
        check_version(h.protocol_version)?;
        let _: SenderKind = self.enumeration("header.sender_kind", h.sender_kind)?;
        self.id("header.sender_id", h.sender_id)?;
        self.within("header.stamp", h.stamp, 0.0, MAX_STAMP)
    }

    fn coord(self, field: &'static str, x: f64) -> R {
        self.within(field, x, -MAX_COORD, MAX_COORD)
    }

    fn point(self, field: &'static str, p: &Option<Point2D>) -> R {
        let p = self.required(field, p)?;
        self.coord(field, p.x)?;
        self.coord(field, p.y)
    }

    fn pose(self, field: &'static str, p: &Option<Pose2D>) -> R {
        let p = self.required(field, p)?;
        self.coord(field, p.x)?;
        self.coord(field, p.y)?;
        self.within(field, p.yaw, -PI - YAW_SLACK, PI + YAW_SLACK)
    }

    fn covariance(self, field: &'static str, c: &Covariance3) -> R {
        let m = &c.m;
        if m.len() != 9 {
            return Err(self.inconsistent(field, "a 3x3 covariance has exactly 9 values"));
        }
        for &x in m {
            self.finite(field, x)?;
        }
        if (0..3).any(|i| m[4 * i] < 0.0) {
            return Err(self.out_of_range(field));
        }
        for i in 0..3 {
            for j in (i + 1)..3 {
                let (a, b) = (m[3 * i + j], m[3 * j + i]);
                if (a - b).abs() > 1e-9 * (1.0 + a.abs().max(b.abs())) {
                    return Err(self.inconsistent(field, "covariance must be symmetric"));
                }
            }
        }
        Ok(())
    }

    fn speeds(self, v: f64, w: f64) -> R {
        self.within("v", v, -MAX_SPEED, MAX_SPEED)?;
        self.within("w", w, -MAX_TURN_RATE, MAX_TURN_RATE)
    }

    fn tile_coords(self, field: &'static str, x: i32, y: i32) -> R {
        // `unsigned_abs`: `i32::MIN.abs()` overflows (a panic with debug assertions, and
        // `i32::MIN` itself, which passes the bound, without them).
        let max = MAX_TILE_COORD.unsigned_abs();
        if x.unsigned_abs() <= max && y.unsigned_abs() <= max {
            Ok(())
        } else {
            Err(self.out_of_range(field))
        }
    }

    /// Digest/request entries: valid, and strictly ascending by (layer, tile_x, tile_y).
    fn tile_versions(self, field: &'static str, entries: &[TileVersion]) -> R {
        let mut prev: Option<(u32, i32, i32)> = None;
        for e in entries {
            self.id(field, e.layer)?;
            self.tile_coords(field, e.tile_x, e.tile_y)?;
            if e.version == 0 {
                return Err(self.out_of_range(field));
            }
            let k = (e.layer, e.tile_x, e.tile_y);
            if prev.is_some_and(|p| p >= k) {
                return Err(self.inconsistent(
                    field,
                    "entries must be strictly ascending by (layer, tile_x, tile_y)",
                ));
            }
            prev = Some(k);
        }
        Ok(())
    }

    /// Robot id lists that must be strictly ascending.
    fn ascending_ids(self, field: &'static str, ids: impl IntoIterator<Item = u32>) -> R {
        let mut prev = None;
        for id in ids {
            self.id(field, id)?;
            if prev.is_some_and(|p| p >= id) {
                return Err(self.inconsistent(field, "robot ids must be strictly ascending"));
            }
            prev = Some(id);
        }
        Ok(())
    }
}

static DEFAULT_HEADER: Header = Header {
    protocol_version: 0,
    sender_kind: 0,
    sender_id: 0,
    seq: 0,
    incarnation: 0,
    stamp: 0.0,
};

/// What one laser range reading means (REP 117; see `LaserScan` in `robot.proto`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Beam {
    /// A return at this range, metres.
    Hit(f32),
    /// +inf: nothing within `range_max`; the beam is free up to `range_max`.
    NoReturn,
    /// -inf: something closer than `range_min`; no usable geometry.
    TooClose,
    /// NaN: an invalid measurement; ignore the beam.
    Invalid,
    /// A finite value outside `[range_min, range_max]`: not allowed on the wire.
    OutOfRange,
}

/// Classifies one range reading of a scan with the given limits (with [`RANGE_SLACK`] for
/// float32 rounding).
pub fn classify_range(r: f32, range_min: f64, range_max: f64) -> Beam {
    if r.is_nan() {
        Beam::Invalid
    } else if r == f32::INFINITY {
        Beam::NoReturn
    } else if r == f32::NEG_INFINITY {
        Beam::TooClose
    } else {
        let r64 = f64::from(r);
        let lo = range_min * (1.0 - RANGE_SLACK) - RANGE_SLACK;
        let hi = range_max * (1.0 + RANGE_SLACK) + RANGE_SLACK;
        if r64 >= lo.max(0.0) && r64 <= hi {
            Beam::Hit(r)
        } else {
            Beam::OutOfRange
        }
    }
}

impl Header {
    /// A header of this protocol version.
    pub fn new(sender_kind: SenderKind, sender_id: u32, seq: u64, stamp: f64) -> Header {
        Header {
            protocol_version: crate::PROTOCOL_VERSION,
            sender_kind: sender_kind as i32,
            sender_id,
            seq,
            incarnation: 0,
            stamp,
        }
    }

    /// The same header with an incarnation id.
    pub fn with_incarnation(mut self, incarnation: u64) -> Header {
        self.incarnation = incarnation;
        self
    }
}

impl LaserScan {
    /// What beam `i` reads, if it exists.
    pub fn beam(&self, i: usize) -> Option<Beam> {
        let r = *self.ranges.get(i)?;
        Some(classify_range(r, self.range_min, self.range_max))
    }

    /// The angle of beam `i` in the sensor frame, radians.
    pub fn beam_angle(&self, i: usize) -> f64 {
        self.angle_min + i as f64 * self.angle_increment
    }
}

impl TileDelta {
    /// Cells per tile (`tile_size²`), 0 without geometry.
    pub fn cell_count(&self) -> usize {
        self.geometry
            .as_ref()
            .map_or(0, |g| g.tile_size as usize * g.tile_size as usize)
    }

    /// The quantised cells (row-major, row 0 at the bottom), decoded from either encoding.
    pub fn cells_i8(&self) -> Result<Vec<i8>, ProtoError> {
        let encoding = V(MessageKind::TileDelta).enumeration("encoding", self.encoding)?;
        cells::decode_cells(&self.cells, encoding, self.cell_count())
    }

    /// Stores `cells` with the smaller of the two encodings.
    pub fn set_cells(&mut self, cells: &[i8]) {
        let (encoding, bytes) = cells::encode_cells_compact(cells);
        self.encoding = encoding as i32;
        self.cells = bytes;
    }

    /// The cells as int16 values of `logodds_scale` log-odds each, decoded from any encoding
    /// (int8 cells widen exactly).
    pub fn cells_i16(&self) -> Result<Vec<i16>, ProtoError> {
        let encoding = V(MessageKind::TileDelta).enumeration("encoding", self.encoding)?;
        cells::decode_cells_i16(&self.cells, encoding, self.cell_count())
    }

    /// Stores int16 `cells` with the smaller of the raw and run-length int16 encodings.
    pub fn set_cells_i16(&mut self, cells: &[i16]) {
        let (encoding, bytes) = cells::encode_cells_i16_compact(cells);
        self.encoding = encoding as i32;
        self.cells = bytes;
    }
}

impl WireMessage for Odometry {
    const KIND: MessageKind = MessageKind::Odometry;
    fn header(&self) -> Option<&Header> {
        self.header.as_ref()
    }
    fn subject(&self) -> Option<u32> {
        Some(self.robot)
    }
    fn validate(&self) -> R {
        let v = V(Self::KIND);
        v.header(&self.header)?;
        v.id("robot", self.robot)?;
        v.pose("pose", &self.pose)?;
        v.speeds(self.v, self.w)?;
        if let Some(c) = &self.covariance {
            v.covariance("covariance", c)?;
        }
        Ok(())
    }
}

impl WireMessage for LaserScan {
    const KIND: MessageKind = MessageKind::LaserScan;
    fn header(&self) -> Option<&Header> {
        self.header.as_ref()
    }
    fn subject(&self) -> Option<u32> {
        Some(self.robot)
    }
    fn validate(&self) -> R {
        let v = V(Self::KIND);
        v.header(&self.header)?;
        v.id("robot", self.robot)?;
        let n = self.ranges.len();
        v.at_most("ranges", n, MAX_BEAMS)?;
        if n == 0 {
            return Err(v.inconsistent("ranges", "a scan has at least one beam"));
        }
        v.within("angle_min", self.angle_min, -TAU, TAU)?;
        v.within("angle_increment", self.angle_increment, -TAU, TAU)?;
        if self.angle_increment == 0.0 {
            return Err(v.out_of_range("angle_increment"));
        }
        if self.angle_increment.abs() * (n - 1) as f64 > TAU + YAW_SLACK {
            return Err(v.inconsistent("angle_increment", "the beams sweep more than a full turn"));
        }
        v.within("range_min", self.range_min, 0.0, MAX_RANGE)?;
        v.within("range_max", self.range_max, 0.0, MAX_RANGE)?;
        if self.range_max <= self.range_min {
            return Err(v.inconsistent("range_max", "range_max must exceed range_min"));
        }
        for &r in &self.ranges {
            if classify_range(r, self.range_min, self.range_max) == Beam::OutOfRange {
                return Err(v.out_of_range("ranges"));
            }
        }
        if self.sensor_offset.is_some() {
            v.pose("sensor_offset", &self.sensor_offset)?;
        }
        Ok(())
    }
}

impl WireMessage for VelocityCommand {
    const KIND: MessageKind = MessageKind::VelocityCommand;
    fn header(&self) -> Option<&Header> {
        self.header.as_ref()
    }
    fn subject(&self) -> Option<u32> {
        Some(self.robot)
    }
    fn validate(&self) -> R {
        let v = V(Self::KIND);
        v.header(&self.header)?;
        v.id("robot", self.robot)?;
        v.speeds(self.v, self.w)?;
        v.within("timeout", self.timeout, 0.0, MAX_CMD_TIMEOUT)
    }
}

impl WireMessage for PoseEstimate {
    const KIND: MessageKind = MessageKind::PoseEstimate;
    fn header(&self) -> Option<&Header> {
        self.header.as_ref()
    }
    fn subject(&self) -> Option<u32> {
        Some(self.robot)
    }
    fn validate(&self) -> R {
        let v = V(Self::KIND);
        v.header(&self.header)?;
        v.id("robot", self.robot)?;
        v.pose("pose", &self.pose)?;
        let c = v.required("covariance", &self.covariance)?;
        v.covariance("covariance", c)
    }
}

impl WireMessage for RobotStatus {
    const KIND: MessageKind = MessageKind::RobotStatus;
    fn header(&self) -> Option<&Header> {
        self.header.as_ref()
    }
    fn subject(&self) -> Option<u32> {
        Some(self.robot)
    }
    fn validate(&self) -> R {
        let v = V(Self::KIND);
        v.header(&self.header)?;
        v.id("robot", self.robot)?;
        let _: RobotState = v.enumeration("state", self.state)?;
        let _: DecisionMode = v.enumeration("mode", self.mode)?;
        v.pose("pose", &self.pose)?;
        if let Some(t) = &self.target {
            v.point("target.viewpoint", &t.viewpoint)?;
            if (t.epoch == 0) != (t.round == 0) {
                return Err(v.inconsistent(
                    "target",
                    "epoch and round are both 0 (self-chosen) or both set",
                ));
            }
        }
        v.within("distance", self.distance, 0.0, f64::MAX)?;
        v.at_most("rejected", self.rejected.len(), MAX_REJECT_ENTRIES)?;
        let mut reasons: Vec<&str> = Vec::with_capacity(self.rejected.len());
        for r in &self.rejected {
            let ok = !r.reason.is_empty()
                && r.reason.len() <= MAX_REASON_LEN
                && r.reason
                    .bytes()
                    .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_');
            if !ok {
                return Err(v.out_of_range("rejected[].reason"));
            }
            reasons.push(&r.reason);
        }
        reasons.sort_unstable();
        if reasons.windows(2).any(|w| w[0] == w[1]) {
            return Err(v.inconsistent("rejected[].reason", "reasons must be unique"));
        }
        Ok(())
    }
}

impl WireMessage for TileDelta {
    const KIND: MessageKind = MessageKind::TileDelta;
    fn header(&self) -> Option<&Header> {
        self.header.as_ref()
    }
    fn subject(&self) -> Option<u32> {
        Some(self.layer)
    }
    fn validate(&self) -> R {
        let v = V(Self::KIND);
        v.header(&self.header)?;
        v.id("layer", self.layer)?;
        v.tile_coords("tile_x/tile_y", self.tile_x, self.tile_y)?;
        if self.version == 0 {
            return Err(v.out_of_range("version"));
        }
        let g = v.required("geometry", &self.geometry)?;
        v.within(
            "geometry.resolution",
            g.resolution,
            MIN_RESOLUTION,
            MAX_RESOLUTION,
        )?;
        if g.tile_size == 0 || g.tile_size > MAX_TILE_SIZE {
            return Err(v.out_of_range("geometry.tile_size"));
        }
        v.coord("geometry.origin_x", g.origin_x)?;
        v.coord("geometry.origin_y", g.origin_y)?;
        let scale = f64::from(g.logodds_scale);
        v.within(
            "geometry.logodds_scale",
            scale,
            0.0,
            f64::from(MAX_LOGODDS_SCALE),
        )?;
        if scale == 0.0 {
            return Err(v.out_of_range("geometry.logodds_scale"));
        }
        let encoding = v.enumeration("encoding", self.encoding)?;
        cells::check_cells(&self.cells, encoding, self.cell_count())
    }
}

impl WireMessage for MapDigest {
    const KIND: MessageKind = MessageKind::MapDigest;
    fn header(&self) -> Option<&Header> {
        self.header.as_ref()
    }
    fn subject(&self) -> Option<u32> {
        Some(self.holder)
    }
    fn validate(&self) -> R {
        let v = V(Self::KIND);
        v.header(&self.header)?;
        v.id("holder", self.holder)?;
        v.at_most("tiles", self.tiles.len(), MAX_DIGEST_ENTRIES)?;
        v.tile_versions("tiles", &self.tiles)
    }
}

impl WireMessage for TileRequest {
    const KIND: MessageKind = MessageKind::TileRequest;
    fn header(&self) -> Option<&Header> {
        self.header.as_ref()
    }
    fn subject(&self) -> Option<u32> {
        Some(self.requester)
    }
    fn validate(&self) -> R {
        let v = V(Self::KIND);
        v.header(&self.header)?;
        v.id("requester", self.requester)?;
        v.at_most("wanted", self.wanted.len(), MAX_REQUEST_ENTRIES)?;
        if self.wanted.is_empty() {
            return Err(v.inconsistent("wanted", "a request names at least one tile"));
        }
        v.tile_versions("wanted", &self.wanted)
    }
}

impl WireMessage for BidReport {
    const KIND: MessageKind = MessageKind::BidReport;
    fn header(&self) -> Option<&Header> {
        self.header.as_ref()
    }
    fn subject(&self) -> Option<u32> {
        Some(self.robot)
    }
    fn validate(&self) -> R {
        let v = V(Self::KIND);
        v.header(&self.header)?;
        v.id("robot", self.robot)?;
        if (self.epoch == 0) != (self.round == 0) {
            return Err(v.inconsistent(
                "round",
                "epoch and round are both 0 (none seen) or both set",
            ));
        }
        v.within("map_stamp", self.map_stamp, 0.0, MAX_STAMP)?;
        v.point("position", &self.position)?;
        v.at_most("targets", self.targets.len(), MAX_TARGETS)?;
        let mut ids: Vec<u32> = Vec::with_capacity(self.targets.len());
        for t in &self.targets {
            v.point("targets[].centroid", &t.centroid)?;
            v.point("targets[].viewpoint", &t.viewpoint)?;
            if t.size == 0 {
                return Err(v.out_of_range("targets[].size"));
            }
            v.within(
                "targets[].information_gain",
                t.information_gain,
                0.0,
                f64::MAX,
            )?;
            if t.path_cost.is_nan() {
                return Err(ProtoError::NonFinite {
                    kind: Self::KIND,
                    field: "targets[].path_cost",
                });
            }
            if t.path_cost < 0.0 {
                return Err(v.out_of_range("targets[].path_cost"));
            }
            let reachable = t.path_cost.is_finite();
            let utility_ok =
                t.utility.is_finite() || (!reachable && t.utility == f64::NEG_INFINITY);
            if !utility_ok {
                return Err(ProtoError::NonFinite {
                    kind: Self::KIND,
                    field: "targets[].utility",
                });
            }
            ids.push(t.id);
        }
        ids.sort_unstable();
        if ids.windows(2).any(|w| w[0] == w[1]) {
            return Err(v.inconsistent("targets[].id", "target ids must be unique within a report"));
        }
        Ok(())
    }
}

impl WireMessage for Assignment {
    const KIND: MessageKind = MessageKind::Assignment;
    fn header(&self) -> Option<&Header> {
        self.header.as_ref()
    }
    fn subject(&self) -> Option<u32> {
        None
    }
    fn validate(&self) -> R {
        let v = V(Self::KIND);
        v.header(&self.header)?;
        v.id("coordinator", self.coordinator)?;
        if self.epoch == 0 {
            return Err(v.out_of_range("epoch"));
        }
        if self.round == 0 {
            return Err(v.out_of_range("round"));
        }
        v.at_most("entries", self.entries.len(), MAX_ROBOTS)?;
        v.at_most("unassigned", self.unassigned.len(), MAX_ROBOTS)?;
        v.at_most("released", self.released.len(), MAX_ROBOTS)?;
        v.ascending_ids("entries[].robot", self.entries.iter().map(|e| e.robot))?;
        v.ascending_ids("unassigned", self.unassigned.iter().copied())?;
        v.ascending_ids("released", self.released.iter().copied())?;
        for e in &self.entries {
            v.point("entries[].viewpoint", &e.viewpoint)?;
            v.point("entries[].centroid", &e.centroid)?;
        }
        let mut all: Vec<u32> = self.entries.iter().map(|e| e.robot).collect();
        all.extend(&self.unassigned);
        all.extend(&self.released);
        all.sort_unstable();
        if all.windows(2).any(|w| w[0] == w[1]) {
            return Err(v.inconsistent(
                "entries/unassigned/released",
                "a robot appears in at most one list",
            ));
        }
        Ok(())
    }
}

impl WireMessage for Intent {
    const KIND: MessageKind = MessageKind::Intent;
    fn header(&self) -> Option<&Header> {
        self.header.as_ref()
    }
    fn subject(&self) -> Option<u32> {
        Some(self.robot)
    }
    fn validate(&self) -> R {
        let v = V(Self::KIND);
        v.header(&self.header)?;
        v.id("robot", self.robot)?;
        v.point("viewpoint", &self.viewpoint)?;
        v.point("centroid", &self.centroid)?;
        v.within("valid_for", self.valid_for, 0.0, MAX_INTENT_VALIDITY)?;
        if self.valid_for == 0.0 {
            return Err(v.out_of_range("valid_for"));
        }
        Ok(())
    }
}

impl WireMessage for GroundTruth {
    const KIND: MessageKind = MessageKind::GroundTruth;
    fn header(&self) -> Option<&Header> {
        self.header.as_ref()
    }
    fn subject(&self) -> Option<u32> {
        None
    }
    fn validate(&self) -> R {
        let v = V(Self::KIND);
        v.header(&self.header)?;
        v.within("sim_time", self.sim_time, 0.0, MAX_STAMP)?;
        v.at_most("robots", self.robots.len(), MAX_ROBOTS)?;
        v.ascending_ids("robots[].robot", self.robots.iter().map(|r| r.robot))?;
        for r in &self.robots {
            v.pose("robots[].pose", &r.pose)?;
            v.speeds(r.v, r.w)?;
        }
        v.within("coverage", self.coverage, 0.0, 1.0)?;
        Ok(())
    }
}
