//! Interoperability with the real PCL: `pcl_convert_pcd_ascii_binary` (Debian package
//! `pcl-tools`) must load every file we write, and what it writes back in each encoding must
//! read back bit-identical to the original.
//!
//! Skips when the tool is not installed, unless `AUTODIDACT_REQUIRE_PCL=1` (CI), where a
//! missing tool is a failure.
//!
//! The PLY converters (`pcl_ply2pcd`, `pcl_pcd2ply`) are checked the same way.
//!
//! PCL's ascii PCD output is compared bit for bit too: we pass precision 9, and 9 significant
//! digits identify every f32 uniquely; colour and label are integers (`U 4`), and NaN is
//! written `nan`, which reads back as the canonical NaN our clouds use.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use cloud_io::PointCloud;
use cloud_io::pcd::{self, Encoding};
use cloud_io::ply::{self, PlyEncoding};
use common::{TempDir, assert_same, sample_cloud};
use shared_types::PointXYZRGB;

const TOOL: &str = "pcl_convert_pcd_ascii_binary";

fn find(tool: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|dir| dir.join(tool))
        .find(|p| p.is_file())
}

/// The tool's path; `None` (after saying why) to skip, unless CI requires PCL.
fn require(tool: &str) -> Option<PathBuf> {
    let found = find(tool);
    if found.is_none() {
        if std::env::var("AUTODIDACT_REQUIRE_PCL").as_deref() == Ok("1") {
            panic!(
                "{tool} not found on PATH but AUTODIDACT_REQUIRE_PCL=1 (apt-get install pcl-tools)"
            );
        }
        eprintln!(
            "skipping: {tool} not found (apt-get install pcl-tools), set AUTODIDACT_REQUIRE_PCL=1 \
             to require it"
        );
    }
    found
}

/// Runs a PCL tool, failing on a non-zero exit or an ERROR line; returns its output.
fn run(tool: &Path, args: &[&std::ffi::OsStr]) -> String {
    let out = Command::new(tool)
        .args(args)
        .output()
        .expect("run PCL tool");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.status.success(),
        "{} {args:?} failed: {text}",
        tool.display()
    );
    assert!(
        !text.contains("ERROR"),
        "{} {args:?} complained: {text}",
        tool.display()
    );
    text
}

/// A cloud with structure, so LZF finds repeats (random clouds exercise the literal
/// fallback instead): a tilted plane with a NaN border and smooth colours.
fn structured_cloud() -> PointCloud {
    let (w, h) = (64u32, 48u32);
    let points = (0..h)
        .flat_map(|v| (0..w).map(move |u| (u, v)))
        .map(|(u, v)| {
            if u < 4 || v >= 44 {
                PointXYZRGB::INVALID
            } else {
                let x = (u as f32 - 32.0) * 0.0125;
                let y = (v as f32 - 24.0) * 0.0125;
                let rgb = 0xFF00_0000 | ((u * 4) << 16) | ((v * 5) << 8) | 0x40;
                PointXYZRGB::new(x, y, 1.0 + 0.25 * y, rgb)
            }
        })
        .collect();
    let mut cloud = PointCloud::organized(w, h, points).unwrap();
    // Viewpoint values PCL's 6-digit header printing keeps exactly.
    cloud.viewpoint.translation = [0.5, -1.25, 2.0];
    cloud.viewpoint.quaternion = [0.5, 0.5, -0.5, 0.5];
    cloud
}

fn convert(tool: &Path, input: &Path, output: &Path, to: Encoding) -> String {
    let code = match to {
        Encoding::Ascii => "0",
        Encoding::Binary => "1",
        Encoding::BinaryCompressed => "2",
    };
    // Precision 9 (ascii): 9 significant digits round-trip any f32.
    run(
        tool,
        &[
            input.as_os_str(),
            output.as_os_str(),
            code.as_ref(),
            "9".as_ref(),
        ],
    )
}

#[test]
fn pcl_reads_our_files_and_we_read_its_output() {
    let Some(tool) = require(TOOL) else { return };
    let dir = TempDir::new("pcl_round_trip");
    let mut labelled = sample_cloud(40, 30, true, true, 11);
    labelled.viewpoint = structured_cloud().viewpoint;
    let clouds = [
        ("structured", structured_cloud()),
        ("random_labelled", labelled),
        ("xyz_only", sample_cloud(25, 1, false, false, 12)),
    ];
    for (name, cloud) in &clouds {
        for ours in Encoding::ALL {
            let input = dir.join(&format!("{name}_{}.pcd", ours.keyword()));
            pcd::write(&input, cloud, ours).unwrap();
            for theirs in Encoding::ALL {
                let output = dir.join(&format!(
                    "{name}_{}_pcl_{}.pcd",
                    ours.keyword(),
                    theirs.keyword()
                ));
                let log = convert(&tool, &input, &output, theirs);
                let fields = match (cloud.has_color, cloud.labels.is_some()) {
                    (true, true) => "x y z rgba label",
                    (true, false) => "x y z rgba",
                    _ => "x y z",
                };
                assert!(
                    log.contains(&format!("with {} points", cloud.len()))
                        && log.contains(&format!("channels: {fields}")),
                    "PCL did not see our points and fields: {log}"
                );
                let back = pcd::read(&output).unwrap();
                let what = format!("{name}: ours {ours:?} -> PCL {theirs:?}");
                assert_same(cloud, &back, &what);
            }
        }
    }
}

/// Our PLY (every encoding) through `pcl_ply2pcd`, and our PCD through `pcl_pcd2ply`
/// (binary and ascii) back into our PLY reader.
#[test]
fn pcl_ply_converters_agree_with_us() {
    let (Some(ply2pcd), Some(pcd2ply)) = (require("pcl_ply2pcd"), require("pcl_pcd2ply")) else {
        return;
    };
    let dir = TempDir::new("pcl_ply");
    let cloud = sample_cloud(50, 1, true, false, 13);
    for enc in PlyEncoding::ALL {
        let ours = dir.join(&format!("ours_{}.ply", enc.keyword()));
        ply::write_points(&ours, &cloud, enc).unwrap();
        let theirs = dir.join(&format!("pcl_{}.pcd", enc.keyword()));
        run(&ply2pcd, &[ours.as_os_str(), theirs.as_os_str()]);
        let mut back = pcd::read(&theirs).unwrap();
        back.viewpoint = cloud.viewpoint; // PLY has none
        assert_same(&cloud, &back, &format!("our {enc:?} PLY -> pcl_ply2pcd"));
    }
    let input = dir.join("ours.pcd");
    pcd::write(&input, &cloud, Encoding::Binary).unwrap();
    for (format, exact) in [("1", true), ("0", false)] {
        let theirs = dir.join(&format!("pcl_{format}.ply"));
        run(
            &pcd2ply,
            &[
                "-format".as_ref(),
                format.as_ref(),
                input.as_os_str(),
                theirs.as_os_str(),
            ],
        );
        let back = ply::read_points(&theirs).unwrap();
        assert_eq!(back.len(), cloud.len());
        for (a, b) in cloud.points.iter().zip(&back.points) {
            assert_eq!(a.rgb, b.rgb, "format {format}");
            for (u, v) in a.position().into_iter().zip(b.position()) {
                // PCL's ascii PLY prints 8 significant digits, one short of what f32
                // needs: allow 1 ulp there; binary must be exact.
                let same = u.to_bits() == v.to_bits() || (u.is_nan() && v.is_nan());
                let close = !exact && (u - v).abs() <= u.abs() * f32::EPSILON;
                assert!(same || close, "format {format}: {u} vs {v}");
            }
        }
    }
}
