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
        cells::decode_cells(&self.cells, self.checked_encoding()?, self.cell_count())
    }

    /// Stores `cells` with the smaller of the two encodings.
    pub fn set_cells(&mut self, cells: &[i8]) {
        self.store_cells(cells::encode_cells_compact(cells));
    }

    /// The cells as int16 values of `logodds_scale` log-odds each, decoded from any encoding
    /// (int8 cells widen exactly).
    pub fn cells_i16(&self) -> Result<Vec<i16>, ProtoError> {
        cells::decode_cells_i16(&self.cells, self.checked_encoding()?, self.cell_count())
    }

    /// Stores int16 `cells` with the smaller of the raw and run-length int16 encodings.
    pub fn set_cells_i16(&mut self, cells: &[i16]) {
        self.store_cells(cells::encode_cells_i16_compact(cells));
    }

    fn checked_encoding(&self) -> Result<CellEncoding, ProtoError> {
        V(MessageKind::TileDelta).enumeration("encoding", self.encoding)
    }

    fn store_cells(&mut self, (encoding, bytes): (CellEncoding, Vec<u8>)) {
        self.encoding = encoding as i32;
        self.cells = bytes;
    }
}

/// Implements [`WireMessage`] for `$t`. `validate` checks the header first (so a newer peer's
/// message is `bad_version` whatever else is wrong), then the subject as an id, then `$check`.
macro_rules! wire_message {
    ($t:ident, Some($subject:ident), $check:expr) => {
        wire_message!(@impl $t, Some(stringify!($subject)), |m: &$t| Some(m.$subject), $check);
    };
    ($t:ident, None, $check:expr) => {
        wire_message!(@impl $t, None, |_: &$t| None, $check);
    };
    (@impl $t:ident, $field:expr, $subject:expr, $check:expr) => {
        impl WireMessage for $t {
            const KIND: MessageKind = MessageKind::$t;
            fn subject(&self) -> Option<u32> {
                let subject: fn(&$t) -> Option<u32> = $subject;
                subject(self)
            }
            fn validate(&self) -> R {
                let v = V(Self::KIND);
                v.header(&self.header)?;
                let field: Option<&'static str> = $field;
                if let (Some(field), Some(id)) = (field, self.subject()) {
                    v.id(field, id)?;
                }
                let check: fn(V, &$t) -> R = $check;
                check(v, self)
            }
        }
    };
}

wire_message!(Odometry, Some(robot), |v, m| {
    v.pose("pose", &m.pose)?;
    v.speeds(m.v, m.w)?;
    if let Some(c) = &m.covariance {
        v.covariance("covariance", c)?;
    }
    Ok(())
});

wire_message!(LaserScan, Some(robot), |v, m| {
    let n = m.ranges.len();
    v.at_most("ranges", n, MAX_BEAMS)?;
    if n == 0 {
        return Err(v.inconsistent("ranges", "a scan has at least one beam"));
    }
    v.within("angle_min", m.angle_min, -TAU, TAU)?;
    v.within("angle_increment", m.angle_increment, -TAU, TAU)?;
    if m.angle_increment == 0.0 {
        return Err(v.out_of_range("angle_increment"));
    }
    if m.angle_increment.abs() * (n - 1) as f64 > TAU + YAW_SLACK {
        return Err(v.inconsistent("angle_increment", "the beams sweep more than a full turn"));
    }
    v.within("range_min", m.range_min, 0.0, MAX_RANGE)?;
    v.within("range_max", m.range_max, 0.0, MAX_RANGE)?;
    if m.range_max <= m.range_min {
        return Err(v.inconsistent("range_max", "range_max must exceed range_min"));
    }
    for &r in &m.ranges {
        if classify_range(r, m.range_min, m.range_max) == Beam::OutOfRange {
            return Err(v.out_of_range("ranges"));
        }
    }
    if m.sensor_offset.is_some() {
        v.pose("sensor_offset", &m.sensor_offset)?;
    }
    Ok(())
});

wire_message!(VelocityCommand, Some(robot), |v, m| {
    v.speeds(m.v, m.w)?;
    v.within("timeout", m.timeout, 0.0, MAX_CMD_TIMEOUT)
});

wire_message!(PoseEstimate, Some(robot), |v, m| {
    v.pose("pose", &m.pose)?;
    let c = v.required("covariance", &m.covariance)?;
    v.covariance("covariance", c)
});

wire_message!(RobotStatus, Some(robot), |v, m| {
    let _: RobotState = v.enumeration("state", m.state)?;
    let _: DecisionMode = v.enumeration("mode", m.mode)?;
    v.pose("pose", &m.pose)?;
    if let Some(t) = &m.target {
        v.point("target.viewpoint", &t.viewpoint)?;
        if (t.epoch == 0) != (t.round == 0) {
            return Err(v.inconsistent(
                "target",
                "epoch and round are both 0 (self-chosen) or both set",
            ));
        }
    }
    v.within("distance", m.distance, 0.0, f64::MAX)?;
    v.at_most("rejected", m.rejected.len(), MAX_REJECT_ENTRIES)?;
    let mut reasons: Vec<&str> = Vec::with_capacity(m.rejected.len());
    for r in &m.rejected {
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
});

wire_message!(TileDelta, Some(layer), |v, m| {
    v.tile_coords("tile_x/tile_y", m.tile_x, m.tile_y)?;
    if m.version == 0 {
        return Err(v.out_of_range("version"));
    }
    let g = v.required("geometry", &m.geometry)?;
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
    let encoding = v.enumeration("encoding", m.encoding)?;
    cells::check_cells(&m.cells, encoding, m.cell_count())
});

wire_message!(MapDigest, Some(holder), |v, m| {
    v.at_most("tiles", m.tiles.len(), MAX_DIGEST_ENTRIES)?;
    v.tile_versions("tiles", &m.tiles)
});

wire_message!(TileRequest, Some(requester), |v, m| {
    v.at_most("wanted", m.wanted.len(), MAX_REQUEST_ENTRIES)?;
    if m.wanted.is_empty() {
        return Err(v.inconsistent("wanted", "a request names at least one tile"));
    }
    v.tile_versions("wanted", &m.wanted)
});

wire_message!(BidReport, Some(robot), |v, m| {
    if (m.epoch == 0) != (m.round == 0) {
        return Err(v.inconsistent(
            "round",
            "epoch and round are both 0 (none seen) or both set",
        ));
    }
    v.within("map_stamp", m.map_stamp, 0.0, MAX_STAMP)?;
    v.point("position", &m.position)?;
    v.at_most("targets", m.targets.len(), MAX_TARGETS)?;
    let mut ids: Vec<u32> = Vec::with_capacity(m.targets.len());
    for t in &m.targets {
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
                kind: v.0,
                field: "targets[].path_cost",
            });
        }
        if t.path_cost < 0.0 {
            return Err(v.out_of_range("targets[].path_cost"));
        }
        let reachable = t.path_cost.is_finite();
        let utility_ok = t.utility.is_finite() || (!reachable && t.utility == f64::NEG_INFINITY);
        if !utility_ok {
            return Err(ProtoError::NonFinite {
                kind: v.0,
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
});

wire_message!(Assignment, None, |v, m| {
    v.id("coordinator", m.coordinator)?;
    if m.epoch == 0 {
        return Err(v.out_of_range("epoch"));
    }
    if m.round == 0 {
        return Err(v.out_of_range("round"));
    }
    v.at_most("entries", m.entries.len(), MAX_ROBOTS)?;
    v.at_most("unassigned", m.unassigned.len(), MAX_ROBOTS)?;
    v.at_most("released", m.released.len(), MAX_ROBOTS)?;
    v.ascending_ids("entries[].robot", m.entries.iter().map(|e| e.robot))?;
    v.ascending_ids("unassigned", m.unassigned.iter().copied())?;
    v.ascending_ids("released", m.released.iter().copied())?;
    for e in &m.entries {
        v.point("entries[].viewpoint", &e.viewpoint)?;
        v.point("entries[].centroid", &e.centroid)?;
    }
    let mut all: Vec<u32> = m.entries.iter().map(|e| e.robot).collect();
    all.extend(&m.unassigned);
    all.extend(&m.released);
    all.sort_unstable();
    if all.windows(2).any(|w| w[0] == w[1]) {
        return Err(v.inconsistent(
            "entries/unassigned/released",
            "a robot appears in at most one list",
        ));
    }
    Ok(())
});

wire_message!(Intent, Some(robot), |v, m| {
    v.point("viewpoint", &m.viewpoint)?;
    v.point("centroid", &m.centroid)?;
    v.within("valid_for", m.valid_for, 0.0, MAX_INTENT_VALIDITY)?;
    if m.valid_for == 0.0 {
        return Err(v.out_of_range("valid_for"));
    }
    Ok(())
});

wire_message!(GroundTruth, None, |v, m| {
    v.within("sim_time", m.sim_time, 0.0, MAX_STAMP)?;
    v.at_most("robots", m.robots.len(), MAX_ROBOTS)?;
    v.ascending_ids("robots[].robot", m.robots.iter().map(|r| r.robot))?;
    for r in &m.robots {
        v.pose("robots[].pose", &r.pose)?;
        v.speeds(r.v, r.w)?;
    }
    v.within("coverage", m.coverage, 0.0, 1.0)?;
    Ok(())
});
