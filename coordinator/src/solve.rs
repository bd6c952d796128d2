//! `cairn-coordinator solve FILE REPS`: times the assignment solver on a LAPMAT1 cost matrix.
//!
//! This is the protocol of the `lapbench` harness, so Cairn's solver can be timed side by side with
//! scipy, lap, lapx and the Rust crates on the same files. After each solve it prints one line
//! `<solve_ms> <total_cost> <cpu_ms>` and flushes: wall time of the solve only, the sum of the
//! chosen original costs (`{:?}` round-trip for f64, an exact integer for i64), and the CPU time
//! of the same solve (the harness's noise-resistant metric). Inputs it cannot take give a
//! single `skip <reason>` line and exit status 0.
//!
//! LAPMAT1, little-endian: magic `LAPMAT1\0`; u32 dtype (1 = f64, 2 = i64); u32 reserved (0);
//! u64 rows; u64 cols; rows·cols values, row-major, 8 bytes each. The file size must be exactly
//! `32 + 8·rows·cols`.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, bail};
use cairn_core::assign::{Assignment, CostMatrix, MAX_ABS_COST, Solver};

/// Largest integer magnitude solved exactly through the f64 solver, divided by the number of
/// pairs: every dual and reduced cost is a sum of at most a few matched costs, so keeping
/// `(pairs + 2) · 4 · max|c|` below 2^53 keeps every intermediate an exactly representable integer.
const F64_EXACT: f64 = 9_007_199_254_740_992.0;

/// Values of a LAPMAT1 file.
#[derive(Debug)]
enum Values {
    F64(Vec<f64>),
    I64(Vec<i64>),
}

/// A parsed LAPMAT1 file.
#[derive(Debug)]
struct LapMat {
    rows: usize,
    cols: usize,
    values: Values,
}

/// Parses a LAPMAT1 file; errors name the file.
fn parse(path: &Path, bytes: &[u8]) -> anyhow::Result<LapMat> {
    let name = path.display();
    if bytes.len() < 32 {
        bail!(
            "{name}: {} bytes, shorter than the 32-byte LAPMAT1 header",
            bytes.len()
        );
    }
    if &bytes[0..8] != b"LAPMAT1\0" {
        bail!("{name}: not a LAPMAT1 file (bad magic)");
    }
    let u32_at =
        |o: usize| u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
    let u64_at = |o: usize| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&bytes[o..o + 8]);
        u64::from_le_bytes(b)
    };
    let dtype = u32_at(8);
    let reserved = u32_at(12);
    if reserved != 0 {
        bail!("{name}: reserved header field is {reserved}, expected 0");
    }
    let (rows, cols) = (u64_at(16), u64_at(24));
    let expected = rows
        .checked_mul(cols)
        .and_then(|n| n.checked_mul(8))
        .and_then(|n| n.checked_add(32));
    if expected != Some(bytes.len() as u64) {
        bail!(
            "{name}: {rows}x{cols} matrix needs {} bytes but the file has {}",
            expected.map_or_else(|| "too many".to_string(), |e| e.to_string()),
            bytes.len()
        );
    }
    let rows = usize::try_from(rows).with_context(|| format!("{name}: rows too large"))?;
    let cols = usize::try_from(cols).with_context(|| format!("{name}: cols too large"))?;
    let body = bytes[32..].chunks_exact(8).map(|c| {
        let mut b = [0u8; 8];
        b.copy_from_slice(c);
        b
    });
    let n = (bytes.len() - 32) / 8;
    let values = match dtype {
        1 => Values::F64(huge_vec(n, body.map(f64::from_le_bytes))),
        2 => Values::I64(huge_vec(n, body.map(i64::from_le_bytes))),
        d => bail!("{name}: unknown dtype {d} (1 = f64, 2 = i64)"),
    };
    Ok(LapMat { rows, cols, values })
}

/// Collects `n` values into a vector whose memory the kernel is asked to back with transparent
/// huge pages before it is first touched (numpy does the same for its large arrays, which the
/// Python solvers in the harness get). A solve streams the whole matrix from memory at least once;
/// with 4 KiB pages a 32 MB matrix costs thousands of TLB misses per sweep.
fn huge_vec<T>(n: usize, values: impl Iterator<Item = T>) -> Vec<T> {
    let mut v = Vec::with_capacity(n);
    advise_huge_pages(v.spare_capacity_mut());
    v.extend(values);
    v
}

/// `madvise(MADV_HUGEPAGE)` on the 2 MiB-aligned part of `buf`; a hint, so failure is ignored.
#[cfg(target_os = "linux")]
fn advise_huge_pages<T>(buf: &mut [T]) {
    const HUGE: usize = 2 << 20;
    const MADV_HUGEPAGE: i32 = 14;
    unsafe extern "C" {
        fn madvise(addr: *mut std::ffi::c_void, len: usize, advice: i32) -> i32;
    }
    let start = buf.as_mut_ptr() as usize;
    let end = start + std::mem::size_of_val(buf);
    let (lo, hi) = (start.next_multiple_of(HUGE), end / HUGE * HUGE);
    if hi > lo {
        // SAFETY: [lo, hi) lies inside `buf`, memory this process owns; MADV_HUGEPAGE only
        // changes how the kernel backs it, never its contents.
        let _ = unsafe { madvise(lo as *mut std::ffi::c_void, hi - lo, MADV_HUGEPAGE) };
    }
}

/// Huge-page hints are Linux-only.
#[cfg(not(target_os = "linux"))]
fn advise_huge_pages<T>(_buf: &mut [T]) {}

/// Process CPU time in milliseconds (all threads), from `CLOCK_PROCESS_CPUTIME_ID`; `NaN` where
/// unavailable.
#[cfg(target_os = "linux")]
fn process_cpu_ms() -> f64 {
    #[repr(C)]
    struct Timespec {
        tv_sec: i64,
        tv_nsec: i64,
    }
    // std links the C library already; this one declaration avoids a dependency for one call.
    unsafe extern "C" {
        fn clock_gettime(clock: i32, ts: *mut Timespec) -> i32;
    }
    const CLOCK_PROCESS_CPUTIME_ID: i32 = 2;
    let mut ts = Timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid clock id and a valid, writable timespec with the C layout of 64-bit Linux.
    let rc = unsafe { clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 * 1e3 + ts.tv_nsec as f64 / 1e6
}

/// Process CPU time is only read on Linux; elsewhere the field is `NaN`.
#[cfg(not(target_os = "linux"))]
fn process_cpu_ms() -> f64 {
    f64::NAN
}

/// Runs the subcommand: reads `file`, solves it `reps` times, prints one line per solve.
pub fn run(file: &Path, reps: u32) -> anyhow::Result<()> {
    let bytes = std::fs::read(file).with_context(|| format!("reading {}", file.display()))?;
    let lap = parse(file, &bytes)?;
    drop(bytes);
    let out = std::io::stdout();
    let mut out = out.lock();

    let (matrix, ints) = match lap.values {
        Values::F64(v) => (CostMatrix::new(lap.rows, lap.cols, v), None),
        Values::I64(v) => {
            let pairs = lap.rows.min(lap.cols) as f64;
            let max = v.iter().map(|x| x.unsigned_abs()).max().unwrap_or(0) as f64;
            if (pairs + 2.0) * 4.0 * max > F64_EXACT || max > MAX_ABS_COST {
                writeln!(out, "skip i64 costs too large to solve exactly in f64")?;
                return Ok(());
            }
            let f = huge_vec(v.len(), v.iter().map(|&x| x as f64));
            (CostMatrix::new(lap.rows, lap.cols, f), Some(v))
        }
    };
    let matrix = match matrix {
        Ok(m) => m,
        Err(e) => {
            writeln!(out, "skip {e}")?;
            return Ok(());
        }
    };

    // One solver for all repetitions, as the coordinator keeps one across rounds: after the first
    // solve its buffers are reused (each solve is still cold: `solve_into` ignores earlier state).
    let mut solver = Solver::new();
    let mut a = Assignment::default();
    for _ in 0..reps {
        let (t0, c0) = (Instant::now(), process_cpu_ms());
        solver
            .solve_into(&matrix, &mut a)
            .with_context(|| format!("solving {}", file.display()))?;
        let (cpu, ms) = (process_cpu_ms() - c0, t0.elapsed().as_secs_f64() * 1e3);
        let cost = match &ints {
            Some(v) => {
                let mut s: i64 = 0;
                for (r, c) in a.pairs() {
                    s = s
                        .checked_add(v[r * lap.cols + c])
                        .context("i64 total cost overflows")?;
                }
                s.to_string()
            }
            None => format!("{:?}", a.total_cost),
        };
        writeln!(out, "{ms:.4} {cost} {cpu:.4}")?;
        out.flush()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(dtype: u32, rows: u64, cols: u64, vals: &[[u8; 8]]) -> Vec<u8> {
        let mut b = b"LAPMAT1\0".to_vec();
        b.extend_from_slice(&dtype.to_le_bytes());
        b.extend_from_slice(&0u32.to_le_bytes());
        b.extend_from_slice(&rows.to_le_bytes());
        b.extend_from_slice(&cols.to_le_bytes());
        for v in vals {
            b.extend_from_slice(v);
        }
        b
    }

    #[test]
    fn parses_f64_and_i64() {
        let p = Path::new("m.lapm");
        let f = file(1, 1, 2, &[1.5f64.to_le_bytes(), 2.0f64.to_le_bytes()]);
        let m = parse(p, &f).unwrap();
        assert_eq!((m.rows, m.cols), (1, 2));
        assert!(matches!(m.values, Values::F64(ref v) if v == &[1.5, 2.0]));
        let f = file(2, 2, 1, &[7i64.to_le_bytes(), (-3i64).to_le_bytes()]);
        let m = parse(p, &f).unwrap();
        assert!(matches!(m.values, Values::I64(ref v) if v == &[7, -3]));
    }

    #[test]
    fn rejects_bad_files_naming_them() {
        let p = Path::new("bad.lapm");
        let short = file(1, 2, 2, &[1.0f64.to_le_bytes()]);
        let e = parse(p, &short).unwrap_err().to_string();
        assert!(e.contains("bad.lapm") && e.contains("needs"), "{e}");
        let mut magic = file(1, 0, 0, &[]);
        magic[0] = b'X';
        assert!(
            parse(p, &magic)
                .unwrap_err()
                .to_string()
                .contains("bad.lapm")
        );
        let dtype = file(3, 0, 0, &[]);
        assert!(parse(p, &dtype).unwrap_err().to_string().contains("dtype"));
        assert!(parse(p, &[0u8; 5]).is_err());
        let huge = file(1, u64::MAX, 3, &[]);
        assert!(parse(p, &huge).is_err());
    }
}
