//! `autodidact eval-mesh MESH --truth MESH`: Chamfer distance and F-score of a mesh against
//! the truth (PLY or OBJ, metres), both surfaces sampled uniformly by area, distances point
//! to surface.
//!
//! `--json` prints `chamfer_mm`, `fscore_5mm`, `fscore_10mm`, `precision_5mm`,
//! `recall_5mm`, `precision_10mm`, `recall_10mm`, `accuracy_mm` (mesh → truth),
//! `completeness_mm` (truth → mesh), `hausdorff_mm`, `samples`, `seed`, `mesh`, `truth`,
//! `time_ms`.

use std::path::Path;
use std::time::Instant;

use mesh::EvalConfig;
use serde::Serialize;

#[derive(Debug, Serialize)]
pub struct EvalReport {
    pub mesh: String,
    pub truth: String,
    pub chamfer_mm: f64,
    pub fscore_5mm: f64,
    pub fscore_10mm: f64,
    pub precision_5mm: f64,
    pub recall_5mm: f64,
    pub precision_10mm: f64,
    pub recall_10mm: f64,
    pub accuracy_mm: f64,
    pub completeness_mm: f64,
    pub hausdorff_mm: f64,
    pub samples: usize,
    pub seed: u64,
    pub time_ms: f64,
}

pub fn eval_mesh(
    mesh_file: &Path,
    truth_file: &Path,
    samples: usize,
    seed: u64,
    json: bool,
) -> Result<String, String> {
    let start = Instant::now();
    let m = cloud_io::read_mesh(mesh_file).map_err(|e| e.to_string())?;
    let t = cloud_io::read_mesh(truth_file).map_err(|e| e.to_string())?;
    let config = EvalConfig {
        samples,
        seed,
        thresholds_m: vec![0.005, 0.010],
    };
    let e = mesh::evaluate(&m, &t, &config).map_err(|e| {
        let e = e.to_string();
        // Name the file, not only its role.
        e.replace("reconstructed mesh:", &format!("{}:", mesh_file.display()))
            .replace("truth mesh:", &format!("{} (truth):", truth_file.display()))
    })?;
    let (f5, f10) = (e.fscores[0], e.fscores[1]);
    let report = EvalReport {
        mesh: mesh_file.display().to_string(),
        truth: truth_file.display().to_string(),
        chamfer_mm: e.chamfer_mm,
        fscore_5mm: f5.fscore,
        fscore_10mm: f10.fscore,
        precision_5mm: f5.precision,
        recall_5mm: f5.recall,
        precision_10mm: f10.precision,
        recall_10mm: f10.recall,
        accuracy_mm: e.accuracy_mm,
        completeness_mm: e.completeness_mm,
        hausdorff_mm: e.hausdorff_mm,
        samples: e.samples,
        seed,
        time_ms: start.elapsed().as_secs_f64() * 1e3,
    };
    if json {
        return serde_json::to_string_pretty(&report).map_err(|e| e.to_string());
    }
    Ok(format!(
        "Chamfer {:.3} mm (accuracy {:.3}, completeness {:.3}, max {:.2}); F@5mm {:.4} (P {:.4}, R {:.4}); F@10mm {:.4} (P {:.4}, R {:.4}); {} samples per surface, {:.0} ms",
        report.chamfer_mm,
        report.accuracy_mm,
        report.completeness_mm,
        report.hausdorff_mm,
        report.fscore_5mm,
        report.precision_5mm,
        report.recall_5mm,
        report.fscore_10mm,
        report.precision_10mm,
        report.recall_10mm,
        report.samples,
        report.time_ms
    ))
}
