//! Replay backend: recorded clouds (PCD, or PLY) from a file, a folder or a glob.
//!
//! Files play in name order (recorders name frames by time, so name order is time order).
//! A file that cannot be read stops the replay with its name and the reason: skipping it
//! would hand downstream a sequence with a hole nobody asked for.

use std::path::{Path, PathBuf};

use crate::error::CaptureError;
use crate::source::{Frame, FrameSource};

/// Replays a list of files, optionally looping.
#[derive(Debug)]
pub struct ReplaySource {
    files: Vec<PathBuf>,
    next: usize,
    looping: bool,
    source: String,
}

impl ReplaySource {
    /// Resolves `source` (file, folder of `*.pcd`/`*.ply`, or glob) to files in name order.
    pub fn open(source: &Path, looping: bool) -> Result<Self, CaptureError> {
        let files = resolve_files(source)?;
        Ok(Self {
            files,
            next: 0,
            looping,
            source: source.display().to_string(),
        })
    }

    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }
}

fn is_cloud_file(path: &Path) -> bool {
    path.is_file()
        && path
            .extension()
            .map(|e| e.eq_ignore_ascii_case("pcd") || e.eq_ignore_ascii_case("ply"))
            .unwrap_or(false)
}

/// The files a replay source names, in name order.
pub fn resolve_files(source: &Path) -> Result<Vec<PathBuf>, CaptureError> {
    let pattern = source.display().to_string();
    let fail = |reason: String| CaptureError::NoFrames {
        pattern: pattern.clone(),
        reason,
    };
    let mut files: Vec<PathBuf> = if source.is_file() {
        vec![source.to_path_buf()]
    } else if source.is_dir() {
        std::fs::read_dir(source)
            .map_err(|e| fail(format!("cannot list the folder: {e}")))?
            .filter_map(|entry| entry.ok().map(|e| e.path()))
            .filter(|p| is_cloud_file(p))
            .collect()
    } else if pattern.contains(['*', '?', '[']) {
        glob::glob(&pattern)
            .map_err(|e| fail(format!("not a valid glob: {e}")))?
            .filter_map(Result::ok)
            .filter(|p| p.is_file())
            .collect()
    } else {
        return Err(fail("no such file or folder".into()));
    };
    if files.is_empty() {
        return Err(fail("matches no .pcd or .ply file".into()));
    }
    files.sort();
    Ok(files)
}

/// When a recorder's file name says the frame was taken (Unix ns): PCL grabber names
/// (`frame_20121214T142255.814212.pcd`, UTC) or a trailing microsecond Unix stamp
/// (`…_1428580506606673.pcd`, as in HAF recordings). 0 when the name says nothing.
pub fn origin_stamp_from_name(path: &Path) -> u64 {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy())
        .unwrap_or_default();
    // With a fractional part, `file_stem` cut at the last dot: take the whole name then.
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy())
        .unwrap_or_default();
    let name = name.rsplit_once('.').map(|(n, _)| n).unwrap_or(&name);
    if let Some(ns) = iso_basic_stamp(name) {
        return ns;
    }
    let digits: String = stem
        .chars()
        .rev()
        .take_while(|c| c.is_ascii_digit())
        .collect();
    if digits.len() == 16 {
        let us: u64 = digits
            .chars()
            .rev()
            .collect::<String>()
            .parse()
            .unwrap_or(0);
        return us.saturating_mul(1000);
    }
    0
}

/// `YYYYMMDDTHHMMSS[.ffffff]` anywhere in `name`, as UTC.
fn iso_basic_stamp(name: &str) -> Option<u64> {
    let t = name.find('T')?;
    let date = name.get(t.checked_sub(8)?..t)?;
    let time = name.get(t + 1..t + 7)?;
    if !date.bytes().chain(time.bytes()).all(|b| b.is_ascii_digit()) {
        return None;
    }
    let num = |s: &str| s.parse::<i64>().ok();
    let (y, mo, d) = (num(&date[0..4])?, num(&date[4..6])?, num(&date[6..8])?);
    let (h, mi, s) = (num(&time[0..2])?, num(&time[2..4])?, num(&time[4..6])?);
    if !(1..=12).contains(&mo) || !(1..=31).contains(&d) || h > 23 || mi > 59 || s > 60 {
        return None;
    }
    let frac_ns = name
        .get(t + 7..)
        .and_then(|rest| rest.strip_prefix('.'))
        .map(|f| {
            let digits: String = f
                .chars()
                .take_while(|c| c.is_ascii_digit())
                .take(9)
                .collect();
            let scale = 10u64.pow(9 - digits.len() as u32);
            digits.parse::<u64>().unwrap_or(0) * scale
        })
        .unwrap_or(0);
    let days = days_from_civil(y, mo, d);
    let secs = days * 86_400 + h * 3600 + mi * 60 + s;
    u64::try_from(secs)
        .ok()
        .map(|s| s * 1_000_000_000 + frac_ns)
}

/// Days since 1970-01-01 of a proleptic Gregorian date (H. Hinnant's algorithm).
fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

impl FrameSource for ReplaySource {
    fn next_frame(&mut self) -> Result<Option<Frame>, CaptureError> {
        if self.next == self.files.len() {
            if !self.looping {
                return Ok(None);
            }
            self.next = 0;
        }
        let file = self.files[self.next].clone();
        self.next += 1;
        let cloud = cloud_io::read_cloud(&file)?;
        if cloud.points.is_empty() {
            return Err(CaptureError::Empty { file });
        }
        Ok(Some(Frame {
            origin_stamp_ns: origin_stamp_from_name(&file),
            cloud,
            origin: file,
            truth: None,
        }))
    }

    fn describe(&self) -> String {
        format!(
            "replay of {} file(s) from {}{}",
            self.files.len(),
            self.source,
            if self.looping { ", looping" } else { "" }
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pcl_grabber_names_give_utc_stamps() {
        let ns = origin_stamp_from_name(Path::new("x/frame_20121214T142255.814212.pcd"));
        // 2012-12-14 14:22:55.814212 UTC
        assert_eq!(ns, 1_355_494_975_814_212_000);
    }

    #[test]
    fn microsecond_suffix_names_give_stamps() {
        let ns = origin_stamp_from_name(Path::new("haf_table1_mult_obj_rcs_1428580506606673.pcd"));
        assert_eq!(ns, 1_428_580_506_606_673_000);
        assert_eq!(origin_stamp_from_name(Path::new("learn0.pcd")), 0);
        assert_eq!(origin_stamp_from_name(Path::new("T.pcd")), 0);
    }

    #[test]
    fn missing_sources_are_explained() {
        let err = resolve_files(Path::new("/nonexistent/scene.pcd"))
            .unwrap_err()
            .to_string();
        assert_eq!(
            err,
            "replay source /nonexistent/scene.pcd: no such file or folder"
        );
        let err = resolve_files(Path::new("/nonexistent/*.pcd"))
            .unwrap_err()
            .to_string();
        assert!(err.ends_with("matches no .pcd or .ply file"), "{err}");
    }

    #[test]
    fn folder_replays_in_name_order_and_loops() {
        let dir = std::env::temp_dir().join(format!("adt_replay_order_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (name, z) in [("b.pcd", 2.0f32), ("a.pcd", 1.0), ("c.txt", 0.0)] {
            let cloud = cloud_io::PointCloud::unorganized(vec![shared_types::PointXYZRGB::new(
                0.0, 0.0, z, 0,
            )]);
            if name.ends_with(".pcd") {
                cloud_io::pcd::write(&dir.join(name), &cloud, cloud_io::pcd::Encoding::Ascii)
                    .unwrap();
            } else {
                std::fs::write(dir.join(name), "not a cloud").unwrap();
            }
        }
        let mut src = ReplaySource::open(&dir, true).unwrap();
        assert_eq!(src.files().len(), 2);
        let zs: Vec<f32> = (0..5)
            .map(|_| src.next_frame().unwrap().unwrap().cloud.points[0].z)
            .collect();
        assert_eq!(zs, [1.0, 2.0, 1.0, 2.0, 1.0]);
        let mut once = ReplaySource::open(&dir.join("*.pcd"), false).unwrap();
        assert!(once.next_frame().unwrap().is_some());
        assert!(once.next_frame().unwrap().is_some());
        assert!(once.next_frame().unwrap().is_none());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_broken_file_stops_the_replay_naming_it() {
        let dir = std::env::temp_dir().join(format!("adt_replay_broken_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("bad.pcd"), "VERSION 0.7\nFIELDS x y z\n").unwrap();
        let mut src = ReplaySource::open(&dir, false).unwrap();
        let err = src.next_frame().unwrap_err().to_string();
        assert!(err.contains("bad.pcd"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
