//! Durable output files: written whole or not at all, and output directories checked before a
//! long run starts rather than after it.
//!
//! [`write_atomic`] writes to a temporary file beside the target, flushes it to the disk, renames
//! it over the target and flushes the directory: a reader (or a process killed mid-write, or a
//! power cut) sees the old file or the new one, never half of one. [`probe_dir`] proves that a
//! directory is or can be made writable, without making it, so `--out /proc/x` fails in a
//! millisecond instead of after an hour of simulation, and a run refused for bad input leaves
//! nothing behind.

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically (see the module docs).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path.file_name().ok_or_else(|| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{} names no file", path.display()),
        )
    })?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".{}.tmp", std::process::id()));
    let tmp = dir.join(tmp_name);
    let written = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written?;
    // The rename is durable once the directory is; not every filesystem lets a directory be
    // opened and synced, and the file is in place either way.
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Checks that `dir` is a directory a file can be written in, or that it can be created: its
/// nearest existing ancestor is such a directory. Creates nothing (a probe file is written and
/// removed).
pub fn probe_dir(dir: &Path) -> std::io::Result<()> {
    let mut at = dir;
    loop {
        match std::fs::metadata(at) {
            Ok(m) if m.is_dir() => break,
            Ok(_) => {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::NotADirectory,
                    format!("{} is not a directory", at.display()),
                ));
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound && at != Path::new(".") => {
                at = match at.parent() {
                    Some(p) if !p.as_os_str().is_empty() => p,
                    _ => Path::new("."),
                };
            }
            Err(e) => return Err(e),
        }
    }
    let probe = at.join(format!(".cairn-probe.{}", std::process::id()));
    std::fs::write(&probe, b"probe")?;
    std::fs::remove_file(&probe)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("cairn-fsio-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn writes_replace_whole_files_and_leave_nothing_behind() {
        let d = scratch("write");
        probe_dir(&d.join("deeper")).unwrap();
        assert!(!d.exists(), "probing creates nothing");
        std::fs::create_dir_all(&d).unwrap();
        let f = d.join("report.json");
        write_atomic(&f, b"first").unwrap();
        write_atomic(&f, b"second").unwrap();
        assert_eq!(std::fs::read(&f).unwrap(), b"second");
        let names: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("report.json")]);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn unwritable_places_fail_at_once() {
        assert!(probe_dir(Path::new("/proc/cairn-out")).is_err());
        assert!(write_atomic(Path::new("/proc/cairn-out/report.json"), b"x").is_err());
        let d = scratch("file");
        std::fs::create_dir_all(&d).unwrap();
        let f = d.join("plain");
        std::fs::write(&f, b"x").unwrap();
        // A file where the directory should be.
        assert!(probe_dir(&f.join("out")).is_err());
        std::fs::remove_dir_all(&d).unwrap();
    }
}
