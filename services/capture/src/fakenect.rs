//! Recordings in libfreenect's fakenect format, written in Rust, so the Kinect backend can be
//! tested on frames of the simulated Kinect without a device (hardware reference §3.6).
//!
//! The format, as `fakenect/record.c` writes it and `fakenect/fakenect.c` reads it (checked
//! against the strings of Debian's 0.5.3 `fakenect-record` and fakenect `libfreenect.so`):
//!
//! * a folder with `INDEX.txt`: one file name per line, in the order the frames arrived;
//! * file names `%c-%f-%u.%s`: the kind (`d` depth, `r` RGB, `a` accelerometer), the wall
//!   clock when the frame arrived in seconds (C's `%f`: six decimals), the device's u32
//!   timestamp, the extension (`pgm`, `ppm`, `dump`). Replay parses them with
//!   `"%c-%lf-%u-%*s"` and sleeps between records as the recorded times say;
//! * depth `d-….pgm`: the header `P5 640 480 65535` and one newline, then the 640 × 480 u16
//!   values exactly as libfreenect delivered them, in the machine's byte order (little
//!   endian here, unlike a PGM's big endian): raw 11-bit disparity, `FREENECT_DEPTH_11BIT`,
//!   2047 = no data;
//! * RGB `r-….ppm`: `P6 640 480 255`, a newline, 640 × 480 × 3 bytes R, G, B;
//! * fakenect skips everything up to the first newline and copies the mode's bytes, so the
//!   header must be one line.
//!
//! The packaged fakenect (0.5.3) replays only `FREENECT_DEPTH_11BIT` and `FREENECT_VIDEO_RGB`
//! (its mode lookups assert those formats: registered millimetres abort the process), and
//! ends with "No more lines" after the last record instead of looping. Newer upstream
//! versions also read a `device.json` with registration data and replay MM / REGISTERED;
//! it is not written here.
//!
//! [`record_scene`] renders frames of a scene with the simulated Kinect and writes, per
//! frame, its RGB image then its depth image (the backend pairs a depth frame with the
//! newest colour image), 1/30 s apart.

use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use cloud_io::PointCloud;
use sim::kinect::{KinectConfig, RAW_NO_DATA, depth_to_raw};
use sim::render::KinectSim;
use sim::scene::Scene;
use sim::truth::{render_scene, scene_poses};

use crate::kinect::{DEPTH_PIXELS, HEIGHT, RGB_BYTES, WIDTH};

/// The one-line header of a depth frame.
pub const DEPTH_HEADER: &str = "P5 640 480 65535\n";
/// The one-line header of an RGB frame.
pub const RGB_HEADER: &str = "P6 640 480 255\n";

#[derive(Debug, thiserror::Error)]
pub enum FakenectError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {reason}")]
    Format { path: PathBuf, reason: String },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> FakenectError + '_ {
    move |source| FakenectError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// A record's file name: `kind-time-timestamp.ext`, as `record.c`'s `"%c-%f-%u.%s"`.
pub fn record_name(kind: char, time_s: f64, timestamp: u32, extension: &str) -> String {
    format!("{kind}-{time_s:.6}-{timestamp}.{extension}")
}

/// Writes a fakenect folder frame by frame.
pub struct FakenectWriter {
    dir: PathBuf,
    index: BufWriter<File>,
    index_path: PathBuf,
    frames: usize,
    bytes: Vec<u8>,
}

impl FakenectWriter {
    /// Creates `dir` (and its parents) and its `INDEX.txt`; refuses a folder that already
    /// has one, as `fakenect-record` does, rather than mix two recordings.
    pub fn create(dir: &Path) -> Result<Self, FakenectError> {
        fs::create_dir_all(dir).map_err(io(dir))?;
        let index_path = dir.join("INDEX.txt");
        let file = File::options()
            .write(true)
            .create_new(true)
            .open(&index_path)
            .map_err(|e| {
                if e.kind() == std::io::ErrorKind::AlreadyExists {
                    FakenectError::Format {
                        path: index_path.clone(),
                        reason: "already exists: record into an empty folder".into(),
                    }
                } else {
                    io(&index_path)(e)
                }
            })?;
        Ok(Self {
            dir: dir.to_path_buf(),
            index: BufWriter::new(file),
            index_path,
            frames: 0,
            bytes: Vec::with_capacity(DEPTH_HEADER.len() + RGB_BYTES),
        })
    }

    /// Appends one frame taken at `time_s` (Unix seconds) with device timestamp
    /// `timestamp`: the RGB record (`WIDTH × HEIGHT × 3` bytes), then the depth record
    /// (`WIDTH × HEIGHT` raw 11-bit values).
    pub fn write_frame(
        &mut self,
        time_s: f64,
        timestamp: u32,
        raw_depth: &[u16],
        rgb: &[u8],
    ) -> Result<(), FakenectError> {
        if raw_depth.len() != DEPTH_PIXELS || rgb.len() != RGB_BYTES {
            return Err(FakenectError::Format {
                path: self.dir.clone(),
                reason: format!(
                    "a frame is {WIDTH}x{HEIGHT}: {DEPTH_PIXELS} depth values and {RGB_BYTES} \
                     RGB bytes, not {} and {}",
                    raw_depth.len(),
                    rgb.len()
                ),
            });
        }
        if !(time_s.is_finite() && time_s > 0.0) {
            // fakenect takes a recorded time of 0 for "no previous record".
            return Err(FakenectError::Format {
                path: self.dir.clone(),
                reason: format!("record time {time_s} s: must be a positive Unix time"),
            });
        }
        self.bytes.clear();
        self.bytes.extend_from_slice(RGB_HEADER.as_bytes());
        self.bytes.extend_from_slice(rgb);
        self.record('r', time_s, timestamp, "ppm")?;
        self.bytes.clear();
        self.bytes.extend_from_slice(DEPTH_HEADER.as_bytes());
        for d in raw_depth {
            self.bytes.extend_from_slice(&d.to_ne_bytes());
        }
        self.record('d', time_s, timestamp, "pgm")?;
        self.frames += 1;
        Ok(())
    }

    fn record(
        &mut self,
        kind: char,
        time_s: f64,
        timestamp: u32,
        extension: &str,
    ) -> Result<(), FakenectError> {
        let name = record_name(kind, time_s, timestamp, extension);
        let path = self.dir.join(&name);
        fs::write(&path, &self.bytes).map_err(io(&path))?;
        writeln!(self.index, "{name}").map_err(io(&self.index_path))
    }

    /// Flushes the index; returns the number of frames written.
    pub fn finish(mut self) -> Result<usize, FakenectError> {
        self.index.flush().map_err(io(&self.index_path))?;
        Ok(self.frames)
    }
}

/// One record of a fakenect folder, as fakenect would hand it over.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    pub kind: char,
    pub time_s: f64,
    pub timestamp: u32,
    /// The file's bytes after the first newline (the header line).
    pub payload: Vec<u8>,
}

impl Record {
    /// A depth record's values (native byte order, as fakenect copies them).
    pub fn depth(&self) -> Vec<u16> {
        self.payload
            .chunks_exact(2)
            .map(|b| u16::from_ne_bytes([b[0], b[1]]))
            .collect()
    }
}

/// Reads a fakenect folder the way fakenect does: `INDEX.txt` line by line, the kind, time
/// and timestamp from each name, the payload after the header line.
pub fn read_recording(dir: &Path) -> Result<Vec<Record>, FakenectError> {
    let index_path = dir.join("INDEX.txt");
    let index = fs::read_to_string(&index_path).map_err(io(&index_path))?;
    let mut records = Vec::new();
    for (n, line) in index.lines().enumerate() {
        let bad = |reason: String| FakenectError::Format {
            path: index_path.clone(),
            reason: format!("line {}: {line:?}: {reason}", n + 1),
        };
        let mut parts = line.splitn(3, '-');
        let (Some(kind), Some(time), Some(rest)) = (parts.next(), parts.next(), parts.next())
        else {
            return Err(bad("not kind-time-timestamp.ext".into()));
        };
        let mut kind_chars = kind.chars();
        let (Some(kind), None) = (kind_chars.next(), kind_chars.next()) else {
            return Err(bad("the kind must be one character".into()));
        };
        let time_s: f64 = time
            .parse()
            .map_err(|e| bad(format!("time {time:?}: {e}")))?;
        let digits = rest.split('.').next().unwrap_or_default();
        let timestamp: u32 = digits
            .parse()
            .map_err(|e| bad(format!("timestamp {digits:?}: {e}")))?;
        let path = dir.join(line);
        let data = fs::read(&path).map_err(io(&path))?;
        let payload = match data.iter().position(|&b| b == b'\n') {
            Some(p) => data[p + 1..].to_vec(),
            None if kind == 'a' => data,
            None => {
                return Err(FakenectError::Format {
                    path,
                    reason: "no header line (fakenect expects a header on one line)".into(),
                });
            }
        };
        records.push(Record {
            kind,
            time_s,
            timestamp,
            payload,
        });
    }
    Ok(records)
}

/// A simulated frame (organized, base frame, its camera `camera`) as the images a Kinect in
/// `FREENECT_DEPTH_11BIT` mode delivers: each valid point's depth along the optical axis
/// snapped to the nearest raw disparity ([`depth_to_raw`]), 2047 where there is no data; its
/// colour, black where there is no data.
pub fn sim_frame_images(
    cloud: &PointCloud,
    camera: &KinectConfig,
) -> Result<(Vec<u16>, Vec<u8>), String> {
    if (camera.width, camera.height) != (WIDTH, HEIGHT)
        || (cloud.width, cloud.height) != (WIDTH, HEIGHT)
        || cloud.points.len() != DEPTH_PIXELS
    {
        return Err(format!(
            "fakenect records {WIDTH}x{HEIGHT} frames; the camera is {}x{}",
            camera.width, camera.height
        ));
    }
    let to_camera = camera.camera_pose().inverse();
    let mut depth = vec![RAW_NO_DATA; DEPTH_PIXELS];
    let mut rgb = vec![0u8; RGB_BYTES];
    for (i, p) in cloud.points.iter().enumerate() {
        if !p.is_finite() {
            continue;
        }
        let z = (to_camera * nalgebra::Point3::new(p.x, p.y, p.z)).z;
        depth[i] = depth_to_raw(f64::from(z));
        let (r, g, b) = p.rgb_bytes();
        rgb[3 * i..3 * i + 3].copy_from_slice(&[r, g, b]);
    }
    Ok((depth, rgb))
}

/// What [`record_scene`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordSummary {
    pub frames: usize,
    /// Valid depth pixels per frame.
    pub valid: Vec<usize>,
}

/// Renders `frames` frames of `scene` (noise seed `seed`) with the simulated Kinect and
/// writes them to `dir` in fakenect's format, the first at `start_time_s` (Unix s), then at
/// `rate_hz`.
pub fn record_scene(
    scene: &Scene,
    seed: u64,
    frames: usize,
    rate_hz: f64,
    start_time_s: f64,
    dir: &Path,
) -> Result<RecordSummary, String> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(format!("rate {rate_hz} Hz: must be positive"));
    }
    let mut sensor = KinectSim::new(scene.camera.clone(), seed);
    let poses = scene_poses(scene);
    let mut writer = FakenectWriter::create(dir).map_err(|e| e.to_string())?;
    let mut valid = Vec::with_capacity(frames);
    for k in 0..frames {
        let frame = render_scene(&mut sensor, scene, &poses);
        let (depth, rgb) = sim_frame_images(&frame.cloud, &scene.camera)?;
        valid.push(depth.iter().filter(|&&d| d != RAW_NO_DATA).count());
        // The device clock is not used by the backend; any increasing value will do.
        let timestamp = (k as u32).wrapping_mul(1_000_000);
        writer
            .write_frame(start_time_s + k as f64 / rate_hz, timestamp, &depth, &rgb)
            .map_err(|e| e.to_string())?;
    }
    let frames = writer.finish().map_err(|e| e.to_string())?;
    Ok(RecordSummary { frames, valid })
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim::kinect::raw_to_depth;

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("adt_fakenect_{name}_{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn names_follow_record_c() {
        assert_eq!(
            record_name('d', 1294105743.140137, 2352843478, "pgm"),
            "d-1294105743.140137-2352843478.pgm"
        );
        assert_eq!(record_name('r', 12.5, 0, "ppm"), "r-12.500000-0.ppm");
    }

    #[test]
    fn a_frame_round_trips_as_fakenect_reads_it() {
        let dir = temp_dir("round_trip");
        let mut w = FakenectWriter::create(&dir).unwrap();
        let mut depth = vec![RAW_NO_DATA; DEPTH_PIXELS];
        depth[1] = 759;
        depth[DEPTH_PIXELS - 1] = 0x0102;
        let mut rgb = vec![0u8; RGB_BYTES];
        rgb[..3].copy_from_slice(&[1, 2, 3]);
        w.write_frame(1700000000.25, 42, &depth, &rgb).unwrap();
        w.write_frame(1700000000.5, 43, &depth, &rgb).unwrap();
        assert_eq!(w.finish().unwrap(), 2);

        let index = fs::read_to_string(dir.join("INDEX.txt")).unwrap();
        assert_eq!(
            index,
            "r-1700000000.250000-42.ppm\nd-1700000000.250000-42.pgm\n\
             r-1700000000.500000-43.ppm\nd-1700000000.500000-43.pgm\n"
        );
        let pgm = fs::read(dir.join("d-1700000000.250000-42.pgm")).unwrap();
        assert_eq!(&pgm[..17], b"P5 640 480 65535\n");
        assert_eq!(pgm.len(), 17 + 640 * 480 * 2);
        // Native (little-endian) order, as record.c's fwrite of libfreenect's buffer.
        assert_eq!(&pgm[17 + 2..17 + 4], &759u16.to_ne_bytes());
        let ppm = fs::read(dir.join("r-1700000000.250000-42.ppm")).unwrap();
        assert_eq!(&ppm[..15], b"P6 640 480 255\n");
        assert_eq!(ppm.len(), 15 + 640 * 480 * 3);

        let records = read_recording(&dir).unwrap();
        assert_eq!(records.len(), 4);
        assert_eq!((records[1].kind, records[1].timestamp), ('d', 42));
        assert_eq!(records[1].time_s, 1700000000.25);
        assert_eq!(records[1].depth(), depth);
        assert_eq!(records[0].payload, rgb);
        // A second recording into the same folder is refused.
        let err = FakenectWriter::create(&dir).err().unwrap().to_string();
        assert!(err.contains("INDEX.txt: already exists"), "{err}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn wrong_sizes_and_times_are_refused() {
        let dir = temp_dir("refused");
        let mut w = FakenectWriter::create(&dir).unwrap();
        let err = w.write_frame(1.0, 0, &[0; 3], &[0; RGB_BYTES]).unwrap_err();
        assert!(err.to_string().contains("not 3 and 921600"), "{err}");
        let err = w
            .write_frame(0.0, 0, &[0; DEPTH_PIXELS], &[0; RGB_BYTES])
            .unwrap_err();
        assert!(err.to_string().contains("positive Unix time"), "{err}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn simulated_depth_is_recorded_as_its_raw_disparity() {
        let scene = sim::scene::load_scene(Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../config/scenes/table_can.toml"
        )))
        .unwrap();
        let mut sensor = KinectSim::new(scene.camera.clone(), 3);
        let frame = render_scene(&mut sensor, &scene, &scene_poses(&scene));
        let (depth, rgb) = sim_frame_images(&frame.cloud, &scene.camera).unwrap();
        let to_camera = scene.camera.camera_pose().inverse();
        let mut valid = 0;
        for (i, p) in frame.cloud.points.iter().enumerate() {
            if !p.is_finite() {
                assert_eq!(depth[i], RAW_NO_DATA);
                continue;
            }
            valid += 1;
            // The simulator already quantised to a raw step: the raw value gives it back.
            let z = f64::from((to_camera * nalgebra::Point3::new(p.x, p.y, p.z)).z);
            assert!(
                (raw_to_depth(depth[i]).unwrap() - z).abs() < 1e-5,
                "pixel {i}"
            );
            let (r, g, b) = p.rgb_bytes();
            assert_eq!(&rgb[3 * i..3 * i + 3], &[r, g, b]);
        }
        assert_eq!(valid, frame.stats.valid);
        assert!(valid > 100_000, "{valid}");
    }
}
