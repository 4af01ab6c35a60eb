//! The view store (the thesis' PC-controller, 1.2.4): every stored view is on disk before the
//! scheduler moves on, so a crash loses nothing, and the session folder is what the
//! reconstruction reads.
//!
//! ```text
//! LIBRARY/sessions/<session>/
//!   manifest.json          session, object, n, state, and one entry per view
//!   view_01_full.pcd       full-resolution crop (perception's preprocessing 2, 1.2.6)
//!   view_01_low.pcd        low-resolution cluster (what the thesis' eq. 1.1 search uses)
//!   …
//! ```
//!
//! Every file is written to `NAME.tmp`, flushed to the disk (`fsync`), renamed into place and
//! the folder synced: a reader sees the old file or the new one, never half of one. A view is
//! in the session once the manifest that lists it is renamed in; PCDs without a manifest
//! entry (a crash between the two) are overwritten when the view is stored again.

use std::fs::{self, File};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use cloud_io::PointCloud;
use cloud_io::pcd::Encoding;
use thiserror::Error;

pub use shared_types::session::{
    ArmSnapshot, MANIFEST_FILE, Manifest, PendingGoal, SessionState, Turn, ViewEntry,
};

/// Why the store could not do what it was asked.
#[derive(Debug, Error)]
pub enum StoreError {
    #[error("{}: {what}: {source}", .path.display())]
    Io {
        path: PathBuf,
        what: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: {reason}", .path.display())]
    Cloud { reason: String, path: PathBuf },
    #[error("{}: manifest is not valid: {reason}", .path.display())]
    BadManifest { path: PathBuf, reason: String },
    #[error("session {session}: view {index} is out of order (the manifest has {stored} views)")]
    OutOfOrder {
        session: String,
        index: u32,
        stored: u32,
    },
    #[error("session {session}: already {state}, views cannot be added")]
    Closed { session: String, state: String },
    #[error("view {index}: the {which} cloud is empty")]
    EmptyView { index: u32, which: &'static str },
}

fn io(path: &Path, what: &'static str) -> impl FnOnce(std::io::Error) -> StoreError {
    let path = path.to_path_buf();
    move |source| StoreError::Io { path, what, source }
}

/// The clouds of one view.
pub struct ViewClouds<'a> {
    pub full: &'a PointCloud,
    pub low: &'a PointCloud,
}

/// One session folder.
#[derive(Debug)]
pub struct Session {
    dir: PathBuf,
    manifest: Manifest,
}

/// Writes `bytes` (by `write`) to `path` atomically: temporary file, fsync, rename, folder
/// fsync.
fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<&File>) -> Result<(), StoreError>,
) -> Result<(), StoreError> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    let file = File::create(&tmp).map_err(io(&tmp, "create"))?;
    {
        let mut w = BufWriter::new(&file);
        write(&mut w)?;
        w.flush().map_err(io(&tmp, "write"))?;
    }
    file.sync_all().map_err(io(&tmp, "sync"))?;
    fs::rename(&tmp, path).map_err(io(path, "rename into place"))?;
    if let Some(dir) = path.parent() {
        File::open(dir)
            .and_then(|d| d.sync_all())
            .map_err(io(dir, "sync the folder"))?;
    }
    Ok(())
}

impl Session {
    /// A new session folder `root/sessions/<name>` for `views_total` views.
    pub fn create(
        root: &Path,
        name: &str,
        views_total: u32,
        track_id: u32,
        camera_position_m: [f64; 3],
    ) -> Result<Self, StoreError> {
        let dir = root.join("sessions").join(name);
        fs::create_dir_all(&dir).map_err(io(&dir, "create the session folder"))?;
        let s = Self {
            dir,
            manifest: Manifest {
                session: name.into(),
                state: SessionState::Collecting,
                views_total,
                camera_position_m,
                track_id,
                views: Vec::new(),
                reason: String::new(),
                model: String::new(),
                pending_goal: None,
            },
        };
        s.write_manifest()?;
        Ok(s)
    }

    /// Opens an existing session folder.
    pub fn open(dir: &Path) -> Result<Self, StoreError> {
        let path = dir.join(MANIFEST_FILE);
        let text = fs::read_to_string(&path).map_err(io(&path, "read"))?;
        let manifest: Manifest =
            serde_json::from_str(&text).map_err(|e| StoreError::BadManifest {
                path: path.clone(),
                reason: e.to_string(),
            })?;
        for (i, v) in manifest.views.iter().enumerate() {
            if v.index != i as u32 + 1 {
                return Err(StoreError::BadManifest {
                    path,
                    reason: format!("view {} listed at position {}", v.index, i + 1),
                });
            }
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            manifest,
        })
    }

    /// The newest session of `root` still collecting views, or complete and waiting for its
    /// model, to resume after a restart.
    pub fn find_resumable(root: &Path) -> Result<Option<Self>, StoreError> {
        let sessions = root.join("sessions");
        let Ok(entries) = fs::read_dir(&sessions) else {
            return Ok(None);
        };
        let mut dirs: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.join(MANIFEST_FILE).is_file())
            .collect();
        // Session names start with a sortable timestamp: newest last.
        dirs.sort();
        for d in dirs.into_iter().rev() {
            let s = Self::open(&d)?;
            if matches!(
                s.manifest.state,
                SessionState::Collecting | SessionState::Complete
            ) {
                return Ok(Some(s));
            }
        }
        Ok(None)
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    pub fn views_stored(&self) -> u32 {
        self.manifest.views.len() as u32
    }

    fn write_manifest(&self) -> Result<(), StoreError> {
        let path = self.dir.join(MANIFEST_FILE);
        let text =
            serde_json::to_string_pretty(&self.manifest).map_err(|e| StoreError::BadManifest {
                path: path.clone(),
                reason: e.to_string(),
            })?;
        write_atomically(&path, |w| {
            w.write_all(text.as_bytes()).map_err(io(&path, "write"))
        })
    }

    /// Stores view `entry.index` (the next one): both PCDs, then the manifest that lists it.
    /// Returns once everything is on disk.
    pub fn store_view(
        &mut self,
        mut entry: ViewEntry,
        clouds: ViewClouds<'_>,
    ) -> Result<&ViewEntry, StoreError> {
        if self.manifest.state != SessionState::Collecting {
            return Err(StoreError::Closed {
                session: self.manifest.session.clone(),
                state: self.manifest.state.name().into(),
            });
        }
        let next = self.views_stored() + 1;
        if entry.index != next {
            return Err(StoreError::OutOfOrder {
                session: self.manifest.session.clone(),
                index: entry.index,
                stored: self.views_stored(),
            });
        }
        for (which, c) in [
            ("full-resolution", clouds.full),
            ("low-resolution", clouds.low),
        ] {
            if c.finite_count() == 0 {
                return Err(StoreError::EmptyView {
                    index: entry.index,
                    which,
                });
            }
        }
        entry.full = format!("view_{:02}_full.pcd", entry.index);
        entry.low = format!("view_{:02}_low.pcd", entry.index);
        entry.full_points = clouds.full.len();
        entry.low_points = clouds.low.len();
        entry.stored_unix_ns = shared_types::clock::realtime_ns();
        for (name, cloud) in [(&entry.full, clouds.full), (&entry.low, clouds.low)] {
            let path = self.dir.join(name);
            write_atomically(&path, |w| {
                cloud_io::pcd::write_to(w, cloud, Encoding::BinaryCompressed).map_err(|e| {
                    StoreError::Cloud {
                        reason: e.to_string(),
                        path: path.clone(),
                    }
                })
            })?;
        }
        let pending = self.manifest.pending_goal.take();
        // The goal that turned the object since the last view is this view's turn.
        if entry.turn.is_none()
            && let Some(g) = &pending
            && let Some(about_m) = g.turn_about_m
        {
            entry.turn = Some(Turn {
                goal_id: g.goal_id,
                about_m,
                angle_rad: g.angle_rad,
            });
        }
        self.manifest.views.push(entry);
        if self.views_stored() >= self.manifest.views_total {
            self.manifest.state = SessionState::Complete;
        }
        if let Err(e) = self.write_manifest() {
            self.manifest.views.pop();
            self.manifest.state = SessionState::Collecting;
            self.manifest.pending_goal = pending;
            return Err(e);
        }
        Ok(self.manifest.views.last().expect("just pushed"))
    }

    /// Records (or clears) the arm goal in flight, durably, before it is sent.
    pub fn set_pending_goal(&mut self, goal: Option<PendingGoal>) -> Result<(), StoreError> {
        let old = std::mem::replace(&mut self.manifest.pending_goal, goal);
        if let Err(e) = self.write_manifest() {
            self.manifest.pending_goal = old;
            return Err(e);
        }
        Ok(())
    }

    /// Marks the session reconstructed (`model`: the model folder) or abandoned (`reason`).
    pub fn close(&mut self, state: SessionState, detail: &str) -> Result<(), StoreError> {
        let old = (
            self.manifest.state,
            self.manifest.reason.clone(),
            self.manifest.model.clone(),
        );
        self.manifest.state = state;
        match state {
            SessionState::Reconstructed => self.manifest.model = detail.into(),
            _ => self.manifest.reason = detail.into(),
        }
        if let Err(e) = self.write_manifest() {
            (
                self.manifest.state,
                self.manifest.reason,
                self.manifest.model,
            ) = old;
            return Err(e);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::PointXYZRGB;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("adt_store_{name}_{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        d
    }

    fn cloud(n: usize, z: f32) -> PointCloud {
        PointCloud::unorganized(
            (0..n)
                .map(|i| PointXYZRGB::new(i as f32 * 0.001, 0.0, z, 0x00_01_02_03))
                .collect(),
        )
    }

    fn entry(index: u32) -> ViewEntry {
        ViewEntry {
            index,
            nominal_angle_rad: f64::from(index - 1) * std::f64::consts::FRAC_PI_2,
            capture_stamp_ns: 10 * u64::from(index),
            cloud_sequence: u64::from(index),
            stored_unix_ns: 0,
            full: String::new(),
            low: String::new(),
            full_points: 0,
            low_points: 0,
            centroid_m: [0.45, -0.2, 0.55],
            arm: ArmSnapshot::default(),
            turn: None,
            table_plane: Some([0.0, 0.0, 1.0, -0.5]),
        }
    }

    #[test]
    fn views_are_stored_durably_and_a_session_resumes_after_a_crash() {
        let root = tmp("resume");
        let mut s = Session::create(&root, "20261212T1200_track7", 4, 7, [0.0, 0.0, 1.1]).unwrap();
        let (full, low) = (cloud(100, 0.5), cloud(10, 0.5));
        for i in 1..=2 {
            s.store_view(
                entry(i),
                ViewClouds {
                    full: &full,
                    low: &low,
                },
            )
            .unwrap();
        }
        s.set_pending_goal(Some(PendingGoal {
            goal_id: 42,
            command: "manipulate".into(),
            turn_about_m: Some([0.4, -0.2, 0.55]),
            angle_rad: 0.5,
        }))
        .unwrap();
        // A crash between the PCDs and the manifest of view 3: stray PCDs, no entry.
        fs::write(s.dir().join("view_03_full.pcd.tmp"), b"half a file").unwrap();
        drop(s);
        let mut s = Session::find_resumable(&root)
            .unwrap()
            .expect("a session to resume");
        assert_eq!(s.views_stored(), 2);
        assert_eq!(s.manifest().track_id, 7);
        assert_eq!(
            s.manifest().pending_goal.as_ref().map(|g| g.goal_id),
            Some(42)
        );
        let back = cloud_io::read_cloud(&s.dir().join("view_02_full.pcd")).unwrap();
        assert!(back.bits_eq(&full));
        // Out of order is refused; the next one goes in.
        assert!(matches!(
            s.store_view(
                entry(4),
                ViewClouds {
                    full: &full,
                    low: &low
                }
            ),
            Err(StoreError::OutOfOrder { .. })
        ));
        for i in 3..=4 {
            s.store_view(
                entry(i),
                ViewClouds {
                    full: &full,
                    low: &low,
                },
            )
            .unwrap();
        }
        // The pending manipulation became view 3's turn; view 4 had none.
        let turn = s.manifest().views[2].turn.expect("view 3's turn");
        assert_eq!((turn.goal_id, turn.about_m), (42, [0.4, -0.2, 0.55]));
        assert_eq!(s.manifest().views[3].turn, None);
        assert_eq!(s.manifest().state, SessionState::Complete);
        // Complete but without its model: resumed (to ask for the reconstruction).
        let resumed = Session::find_resumable(&root).unwrap().expect("complete");
        assert_eq!(resumed.manifest().state, SessionState::Complete);
        let again = Session::open(s.dir()).unwrap();
        assert_eq!(again.manifest().views.len(), 4);
        assert_eq!(again.manifest().views[3].full, "view_04_full.pcd");
        assert!(matches!(
            s.store_view(
                entry(5),
                ViewClouds {
                    full: &full,
                    low: &low
                }
            ),
            Err(StoreError::Closed { .. })
        ));
        s.close(SessionState::Reconstructed, "models/track7")
            .unwrap();
        assert!(Session::find_resumable(&root).unwrap().is_none());
        assert_eq!(
            Session::open(s.dir()).unwrap().manifest().model,
            "models/track7"
        );
        let _ = fs::remove_dir_all(&root);
    }

    #[test]
    fn empty_views_and_broken_manifests_are_refused_with_the_reason() {
        let root = tmp("bad");
        let mut s = Session::create(&root, "s1", 4, 1, [0.0; 3]).unwrap();
        let nan = PointCloud::unorganized(vec![PointXYZRGB::new(f32::NAN, 0.0, 0.0, 0); 5]);
        let e = s
            .store_view(
                entry(1),
                ViewClouds {
                    full: &nan,
                    low: &cloud(3, 0.5),
                },
            )
            .unwrap_err();
        assert!(e.to_string().contains("full-resolution"), "{e}");
        assert_eq!(s.views_stored(), 0);
        fs::write(s.dir().join("manifest.json"), b"{\"session\": 3}").unwrap();
        let e = Session::open(s.dir()).unwrap_err();
        assert!(e.to_string().contains("manifest"), "{e}");
        let _ = fs::remove_dir_all(&root);
    }
}
