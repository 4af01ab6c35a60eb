//! `autodidact reconstruct SESSION [--config FILE] [--force] [--json]`: what the
//! reconstruction process does for the supervisor, on one session folder by hand: register
//! its views, assemble the mesh, write `LIBRARY/models/<session>/` (mesh.ply, merged.pcd,
//! model.json). For a session the supervisor gave up on, or to rebuild a model with other
//! parameters (`--force`).

use std::path::Path;

use reconstruct::service_config::ReconstructConfig;
use reconstruct::session_job::{Outcome, reconstruct_session};
use shared_types::session::model_dir_for;

/// The config: `config`, else `CONFIG_DIR/reconstruct.toml` when it exists, else the defaults.
fn load(config: Option<&Path>, config_dir: &Path) -> Result<ReconstructConfig, String> {
    let file = match config {
        Some(f) => f.to_path_buf(),
        None => {
            let f = config_dir.join("reconstruct.toml");
            if !f.is_file() {
                return Ok(ReconstructConfig::default());
            }
            f
        }
    };
    ReconstructConfig::load(&file).map_err(|e| e.to_string())
}

/// Builds the model (or finds it built) and returns what to print.
pub fn run(
    session: &Path,
    config: Option<&Path>,
    config_dir: &Path,
    force: bool,
    json: bool,
) -> Result<String, String> {
    let cfg = load(config, config_dir)?;
    let session = std::fs::canonicalize(session)
        .map_err(|e| format!("{}: cannot open the session folder: {e}", session.display()))?;
    if force && let Some(model) = model_dir_for(&session).filter(|m| m.exists()) {
        std::fs::remove_dir_all(&model)
            .map_err(|e| format!("{}: cannot remove the old model: {e}", model.display()))?;
    }
    let o = reconstruct_session(&session, &cfg.job()).map_err(|e| e.to_string())?;
    if json {
        let mut v = serde_json::to_value(&o.record).map_err(|e| e.to_string())?;
        v["model_dir"] = o.model_dir.display().to_string().into();
        v["existed"] = o.existed.into();
        return serde_json::to_string_pretty(&v).map_err(|e| e.to_string());
    }
    Ok(render(&o))
}

fn render(o: &Outcome) -> String {
    let r = &o.record;
    let mut out = format!(
        "{}{}\n",
        o.model_dir.display(),
        if o.existed {
            " (already built; --force rebuilds it)"
        } else {
            ""
        }
    );
    for v in &r.views {
        out += &format!(
            "  view {}: {} points, nominal {:7.2}°, found {:7.2}°, RMS {:.2} mm, {:.0} % within 5 mm\n",
            v.index,
            v.points,
            v.nominal_deg,
            v.found_deg,
            v.rms_mm,
            v.inlier_fraction * 100.0
        );
    }
    out += &format!(
        "  mesh: {} triangles, {}, {:.0} × {:.0} × {:.0} mm, {:.1} cm³ from {} merged points\n",
        r.mesh.triangles,
        if r.mesh.watertight {
            "watertight"
        } else {
            "NOT watertight"
        },
        r.dimensions_m[0] * 1e3,
        r.dimensions_m[1] * 1e3,
        r.dimensions_m[2] * 1e3,
        r.mesh.volume_cm3,
        r.merged_points
    );
    out += &format!(
        "  time: load {:.0} ms, registration {:.0} ms, mesh {:.0} ms, write {:.0} ms, total {:.0} ms",
        r.timings.load_ms,
        r.timings.registration_ms,
        r.timings.mesh_ms,
        r.timings.write_ms,
        r.timings.total_ms
    );
    out
}
