//! Trajectories and how far they are from a reference: the TUM trajectory format and the
//! absolute trajectory error and relative pose error of Sturm, Engelhard, Endres, Burgard and
//! Cremers, "A Benchmark for the Evaluation of RGB-D SLAM Systems", IROS 2012, in the plane.

use std::fmt::Write as _;

use cairn_core::{Pose2, wrap_angle};
use thiserror::Error;

use crate::se2::{between, compose};

/// A pose with its time, seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stamped {
    /// Time, seconds.
    pub t: f64,
    /// The pose.
    pub pose: Pose2,
}

/// A trajectory file that does not parse.
#[derive(Debug, Error, PartialEq)]
pub enum TumError {
    /// A line that is not `t x y z qx qy qz qw` with finite numbers.
    #[error("line {line}: {reason}")]
    Line {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        reason: String,
    },
}

/// Parses a TUM trajectory (`timestamp x y z qx qy qz qw` per line, `#` comments): the planar
/// pose is `x`, `y` and the yaw of the quaternion (its rotation about z; a tilt is ignored).
pub fn parse_tum(text: &str) -> Result<Vec<Stamped>, TumError> {
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let bad = |reason: &str| TumError::Line {
            line: k + 1,
            reason: reason.into(),
        };
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|t| {
                t.parse::<f64>()
                    .map_err(|_| bad(&format!("not a number: {t:?}")))
            })
            .collect::<Result<_, _>>()?;
        if v.len() != 8 {
            return Err(bad(&format!("{} fields, want 8", v.len())));
        }
        if !v.iter().all(|x| x.is_finite()) {
            return Err(bad("a value is not finite"));
        }
        let (qx, qy, qz, qw) = (v[4], v[5], v[6], v[7]);
        let norm = (qx * qx + qy * qy + qz * qz + qw * qw).sqrt();
        if norm < 1e-9 {
            return Err(bad("zero quaternion"));
        }
        let yaw = (2.0 * (qw * qz + qx * qy)).atan2(1.0 - 2.0 * (qy * qy + qz * qz));
        out.push(Stamped {
            t: v[0],
            pose: Pose2::wrapped(v[1], v[2], yaw),
        });
    }
    Ok(out)
}

/// Writes a trajectory in the TUM format (z = 0, yaw as a quaternion about z).
pub fn format_tum(poses: &[Stamped]) -> String {
    let mut s = String::from("# timestamp x y z qx qy qz qw\n");
    for p in poses {
        let h = 0.5 * p.pose.yaw;
        let _ = writeln!(
            s,
            "{:.6} {:.6} {:.6} 0 0 0 {:.9} {:.9}",
            p.t,
            p.pose.x,
            p.pose.y,
            h.sin(),
            h.cos()
        );
    }
    s
}

/// The errors of an estimate against a reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Errors {
    /// Root mean square of the position errors after the best rigid alignment, metres.
    pub ate_rmse: f64,
    /// Root mean square of the translational errors of consecutive relative motions, metres.
    pub rpe_rmse: f64,
    /// Root mean square of the rotational errors of consecutive relative motions, radians.
    pub rpe_rot_rmse: f64,
    /// Poses matched by time.
    pub matched: usize,
    /// The alignment applied to the estimate: reference ≈ alignment ⊕ estimate.
    pub alignment: Pose2,
}

/// Pairs each estimated pose with the reference pose nearest in time, within `tolerance`
/// seconds; both lists sorted by time.
pub fn associate(
    estimate: &[Stamped],
    reference: &[Stamped],
    tolerance: f64,
) -> Vec<(Pose2, Pose2)> {
    let mut out = Vec::new();
    let mut j = 0;
    for e in estimate {
        while j + 1 < reference.len()
            && (reference[j + 1].t - e.t).abs() <= (reference[j].t - e.t).abs()
        {
            j += 1;
        }
        if let Some(r) = reference.get(j)
            && (r.t - e.t).abs() <= tolerance
        {
            out.push((e.pose, r.pose));
        }
    }
    out
}

/// The rigid motion `T` minimising `Σ |T·eᵢ − rᵢ|²` over the positions (Horn's closed form in
/// two dimensions; Umeyama's without scale).
pub fn align(pairs: &[(Pose2, Pose2)]) -> Pose2 {
    let n = pairs.len().max(1) as f64;
    let (mut me, mut mr) = ([0.0; 2], [0.0; 2]);
    for (e, r) in pairs {
        me = [me[0] + e.x / n, me[1] + e.y / n];
        mr = [mr[0] + r.x / n, mr[1] + r.y / n];
    }
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for (e, r) in pairs {
        let (ex, ey) = (e.x - me[0], e.y - me[1]);
        let (rx, ry) = (r.x - mr[0], r.y - mr[1]);
        sxx += ex * rx + ey * ry;
        sxy += ex * ry - ey * rx;
    }
    let yaw = sxy.atan2(sxx);
    let (s, c) = yaw.sin_cos();
    Pose2::new(
        mr[0] - (c * me[0] - s * me[1]),
        mr[1] - (s * me[0] + c * me[1]),
        yaw,
    )
}

/// ATE and RPE (consecutive pairs) of `estimate` against `reference`, matched within
/// `tolerance` seconds; `None` with fewer than two matches.
pub fn errors(estimate: &[Stamped], reference: &[Stamped], tolerance: f64) -> Option<Errors> {
    let pairs = associate(estimate, reference, tolerance);
    if pairs.len() < 2 {
        return None;
    }
    let t = align(&pairs);
    let n = pairs.len() as f64;
    let ate = (pairs
        .iter()
        .map(|(e, r)| {
            let a = compose(t, *e);
            (a.x - r.x).powi(2) + (a.y - r.y).powi(2)
        })
        .sum::<f64>()
        / n)
        .sqrt();
    let (mut st, mut sr) = (0.0, 0.0);
    for w in pairs.windows(2) {
        let de = between(w[0].0, w[1].0);
        let dr = between(w[0].1, w[1].1);
        let d = between(dr, de);
        st += d.x * d.x + d.y * d.y;
        sr += wrap_angle(d.yaw).powi(2);
    }
    let m = (pairs.len() - 1) as f64;
    Some(Errors {
        ate_rmse: ate,
        rpe_rmse: (st / m).sqrt(),
        rpe_rot_rmse: (sr / m).sqrt(),
        matched: pairs.len(),
        alignment: t,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn path() -> Vec<Stamped> {
        (0..50)
            .map(|i| {
                let a = i as f64 * 0.1;
                Stamped {
                    t: i as f64,
                    pose: Pose2::wrapped(3.0 * a.cos(), 2.0 * a.sin(), a),
                }
            })
            .collect()
    }

    #[test]
    fn tum_round_trips() {
        let p = path();
        let back = parse_tum(&format_tum(&p)).expect("parses");
        assert_eq!(back.len(), p.len());
        for (a, b) in p.iter().zip(&back) {
            assert!(
                a.pose.distance(&b.pose) < 1e-5 && wrap_angle(a.pose.yaw - b.pose.yaw).abs() < 1e-8
            );
        }
    }

    #[test]
    fn a_moved_copy_has_no_error_and_noise_has_its_size() {
        let r = path();
        let moved = Pose2::new(10.0, -4.0, 1.2);
        let e: Vec<Stamped> = r
            .iter()
            .map(|s| Stamped {
                t: s.t + 0.001,
                pose: compose(moved, s.pose),
            })
            .collect();
        let err = errors(&e, &r, 0.02).expect("matched");
        assert_eq!(err.matched, r.len());
        assert!(err.ate_rmse < 1e-9 && err.rpe_rmse < 1e-9, "{err:?}");
        // A constant 5 cm sideways shift of every second pose.
        let shifted: Vec<Stamped> = r
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let d = if i % 2 == 0 { 0.05 } else { -0.05 };
                Stamped {
                    t: s.t,
                    pose: compose(s.pose, Pose2::new(0.0, d, 0.0)),
                }
            })
            .collect();
        let err = errors(&shifted, &r, 0.02).expect("matched");
        assert!((err.ate_rmse - 0.05).abs() < 0.005, "{err:?}");
        assert!((err.rpe_rmse - 0.1).abs() < 0.01, "{err:?}");
    }

    #[test]
    fn broken_lines_are_named() {
        assert!(matches!(
            parse_tum("1 2 3"),
            Err(TumError::Line { line: 1, .. })
        ));
        assert!(matches!(
            parse_tum("# c\n1 2 3 0 0 0 x 1"),
            Err(TumError::Line { line: 2, .. })
        ));
        assert!(parse_tum("1 2 3 0 0 0 0 0").is_err());
        assert!(parse_tum("1 NaN 3 0 0 0 0 1").is_err());
        assert_eq!(errors(&path()[..1], &path(), 0.02), None);
    }
}
