//! `autodidact grasp-eval --objects MESH...`: grasp success measured in simulation, in place
//! of the thesis' by-eye verdicts (table 4.2).
//!
//! Each object stands alone on the simulated table at `--trials` random poses (position on
//! the table in front of the camera, any heading, upright). Per trial: the Kinect view is
//! rendered (with its noise model), the perception chain segments and tracks the object, the
//! solver computes a grasp from the full-resolution crop, and the world model checks it:
//!
//! 1. approach: the PG70's palm and open jaws (parry3d cuboids), swept down from the
//!    approach height, must not touch the true mesh or the table;
//! 2. close: both jaws touch, the contacts are inside the friction cone, the grip neither
//!    slips nor lets the object turn out about the grip axis (`sim::world`);
//! 3. lift by 10 cm: the object comes along.
//!
//! An entry of `--objects` is a mesh file (`.obj`, `.ply`, in metres, +z up, origin at the
//! bottom) or a scene file (`.toml`): each of its objects is evaluated on its own, with the
//! scene's mesh orientation, scale and mass.

use std::collections::BTreeMap;
use std::path::Path;

use grasp::config::GraspConfig;
use grasp::gripper_collision::{GripperBody, Part};
use grasp::solver::{GraspRequest, GraspSolver};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d::math::{Pose, Vector as GlamVec};
use parry3d::shape::TriMesh;
use perception::config::PerceptionConfig;
use perception::pipeline::{FrameInput, InputFrame, Perception};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use sim::render::KinectSim;
use sim::scene::{Scene, load_scene, parse_scene};
use sim::truth::render_scene;
use sim::world::World;

use crate::grasp_cmd::verdict_name;

/// Where objects are put: x, y ranges on the table (base frame, m).
const X_RANGE_M: (f32, f32) = (0.55, 0.85);
const Y_RANGE_M: (f32, f32) = (-0.2, 0.2);
/// How far the gripper lifts the object (m).
const LIFT_M: f32 = 0.1;

pub struct EvalOptions<'a> {
    pub objects: &'a [String],
    pub trials: usize,
    pub seed: u64,
    pub config: GraspConfig,
    /// Write the object cloud of every failed trial here (PCD, base frame), for
    /// `autodidact grasp` to look at.
    pub dump: Option<&'a Path>,
    /// Print the world model's account of every failed close to stderr.
    pub verbose: bool,
    /// On a failed trial, put up to this many of the solver's next candidates that pass its
    /// evaluation through the same checks, and count which one would have held: how much a
    /// better ranking (or a retry) could gain. 0: off. Success counts the first grasp only.
    pub alternatives: usize,
}

#[derive(Debug, Serialize)]
pub struct ObjectReport {
    pub mesh: String,
    pub trials: usize,
    pub successes: usize,
    pub success_rate: f64,
    pub failures: BTreeMap<String, usize>,
    pub compute_ms_median: f64,
    pub compute_ms_max: f64,
    /// With `--alternatives`: of the failed trials, how many the k-th alternative (1-based)
    /// would have saved first ("1", "2", ...), and how many none of them ("none").
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub saved_by_alternative: BTreeMap<String, usize>,
}

#[derive(Debug, Serialize)]
pub struct EvalReport {
    pub method: &'static str,
    pub trials_per_object: usize,
    pub seed: u64,
    pub overall_success_rate: f64,
    pub compute_ms_median: f64,
    pub compute_ms_max: f64,
    pub objects: Vec<ObjectReport>,
}

/// One object to evaluate: a one-object scene.
struct EvalObject {
    name: String,
    scene: Scene,
    /// The true mesh for the approach check, object frame.
    shape: TriMesh,
}

fn load_objects(entries: &[String]) -> Result<Vec<EvalObject>, String> {
    let mut out = Vec::new();
    for entry in entries {
        let path = Path::new(entry);
        let is_scene = path.extension().and_then(|e| e.to_str()) == Some("toml");
        let scene = if is_scene {
            load_scene(path).map_err(|e| e.to_string())?
        } else {
            let abs = std::fs::canonicalize(path).map_err(|e| format!("{entry}: {e}"))?;
            let name = path
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("object")
                .to_string();
            let text = format!(
                "[[objects]]\nname = {name:?}\nmesh = {:?}\nposition_m = [0.7, 0.0]\n",
                abs.display().to_string()
            );
            parse_scene(&text, &abs.with_extension("grasp-eval.toml"))
                .map_err(|e| format!("{entry}: {e}"))?
        };
        for object in &scene.objects {
            let mut single = scene.clone();
            let mut o = object.clone();
            o.label = 1;
            single.objects = vec![o];
            let shape = TriMesh::new(
                object
                    .mesh
                    .vertices
                    .iter()
                    .map(|v| GlamVec::new(v[0], v[1], v[2]))
                    .collect(),
                object.mesh.triangles.clone(),
            )
            .map_err(|e| format!("{entry}: {}: mesh: {e:?}", object.name))?;
            out.push(EvalObject {
                name: if is_scene {
                    format!("{entry}#{}", object.name)
                } else {
                    entry.clone()
                },
                scene: single,
                shape,
            });
        }
    }
    if out.is_empty() {
        return Err("--objects: no objects to evaluate".into());
    }
    Ok(out)
}

/// Runs the evaluation.
pub fn grasp_eval(opts: &EvalOptions<'_>) -> Result<EvalReport, String> {
    if opts.trials == 0 {
        return Err("--trials must be at least 1".into());
    }
    let objects = load_objects(opts.objects)?;
    let solver = GraspSolver::new(opts.config.clone());
    let mut all_ms = Vec::new();
    let mut reports = Vec::new();
    let mut successes_total = 0;
    for (k, object) in objects.iter().enumerate() {
        let mut failures = BTreeMap::new();
        let mut saved = BTreeMap::new();
        let mut successes = 0;
        let mut ms = Vec::new();
        for trial in 0..opts.trials {
            let trial_seed = trial_seed(opts.seed, k, trial);
            let mut seen = Vec::new();
            match run_trial(
                object,
                &solver,
                trial_seed,
                &mut ms,
                &mut seen,
                opts.verbose,
                opts.alternatives,
            ) {
                Ok(()) => successes += 1,
                Err((reason, alternative)) => {
                    if let Some(alternative) = alternative {
                        let key = alternative.map_or("none".to_string(), |k| k.to_string());
                        *saved.entry(key).or_insert(0) += 1;
                    }
                    if let Some(dir) = opts.dump
                        && !seen.is_empty()
                    {
                        dump_cloud(dir, &object.name, trial, &reason, &seen)?;
                    }
                    *failures.entry(reason).or_insert(0) += 1
                }
            }
        }
        successes_total += successes;
        all_ms.extend_from_slice(&ms);
        reports.push(ObjectReport {
            mesh: object.name.clone(),
            trials: opts.trials,
            successes,
            success_rate: successes as f64 / opts.trials as f64,
            failures,
            compute_ms_median: median(&mut ms),
            compute_ms_max: ms.iter().copied().fold(0.0, f64::max),
            saved_by_alternative: saved,
        });
    }
    Ok(EvalReport {
        method: opts.config.method.name(),
        trials_per_object: opts.trials,
        seed: opts.seed,
        overall_success_rate: successes_total as f64 / (opts.trials * objects.len()) as f64,
        compute_ms_median: median(&mut all_ms),
        compute_ms_max: all_ms.iter().copied().fold(0.0, f64::max),
        objects: reports,
    })
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// One trial; the failure reason as a stable key.
/// One trial's view of the object: the pose it was put at, the full-resolution cloud
/// perception cut out (into `seen`), and the table height under it.
struct View {
    pose: Isometry3<f32>,
    table_z: Option<f32>,
}

/// Puts the object at the trial's random pose, renders the Kinect frame and runs perception.
fn see(object: &EvalObject, seed: u64, seen: &mut Vec<Point3<f32>>) -> Result<View, String> {
    let scene = &object.scene;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let x = rng.random_range(X_RANGE_M.0..X_RANGE_M.1);
    let y = rng.random_range(Y_RANGE_M.0..Y_RANGE_M.1);
    let yaw = rng.random_range(0.0..std::f32::consts::TAU);
    let top = scene.table.top_z_m;
    let pose = Isometry3::from_parts(
        Translation3::new(x, y, top),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
    );
    let mut sensor = KinectSim::new(scene.camera.clone(), seed);
    let frame = render_scene(&mut sensor, scene, &[pose]);
    let mut perception = Perception::new(PerceptionConfig::default());
    let result = perception
        .process(&FrameInput {
            points: &frame.cloud.points,
            width: frame.cloud.width,
            height: frame.cloud.height,
            frame: InputFrame::Base,
            viewpoint: Some(frame.cloud.viewpoint.translation),
        })
        .map_err(|e| format!("perception_error: {e}"))?;
    if result.track.and_then(|t| t.candidate).is_none() {
        return Err("perception_no_object".into());
    }
    seen.extend(
        perception
            .full_resolution()
            .iter()
            .map(|p| Point3::new(p.x, p.y, p.z)),
    );
    let table_z = result.table.map(|plane| {
        let n = plane.normal;
        -(plane.d + n.x * x + n.y * y) / n.z
    });
    Ok(View { pose, table_z })
}

/// The seed of trial `trial` of object `k`.
fn trial_seed(seed: u64, k: usize, trial: usize) -> u64 {
    seed.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(((k as u64) << 32) | trial as u64)
}

/// One trial: `Err((reason, saved))`, `saved` set when a grasp failed in the world and
/// `alternatives` were asked for: the first of them (1-based) that would have held, if any.
fn run_trial(
    object: &EvalObject,
    solver: &GraspSolver,
    seed: u64,
    compute_ms: &mut Vec<f64>,
    seen: &mut Vec<Point3<f32>>,
    verbose: bool,
    alternatives: usize,
) -> Result<(), (String, Option<Option<usize>>)> {
    let View { pose, table_z } = see(object, seed, seen).map_err(|e| (e, None))?;
    let points = &seen[..];

    // Grasp it.
    let (outcome, others) = solver.solve_with_alternatives(
        &GraspRequest {
            points,
            table_z_m: table_z,
        },
        alternatives,
    );
    compute_ms.push(outcome.compute_ns as f64 / 1e6);
    let Some(g) = outcome.grasp else {
        return Err((
            format!("not_graspable_{}", verdict_name(outcome.verdict)),
            None,
        ));
    };
    check_in_world(object, solver.config(), pose, &g, seed, verbose).map_err(|reason| {
        let saved = others
            .iter()
            .position(|a| check_in_world(object, solver.config(), pose, a, seed, false).is_ok());
        if verbose && alternatives > 0 {
            eprintln!("  chosen: {} -> {reason}", in_object_frame(&pose, &g));
            if let Some(k) = saved {
                eprintln!(
                    "  saved by #{}: {}",
                    k + 1,
                    in_object_frame(&pose, &others[k])
                );
            }
        }
        (reason, (alternatives > 0).then_some(saved.map(|k| k + 1)))
    })
}

/// A grasp as the object sees it (its frame: origin at the bottom centre), for comparing
/// grasps across poses.
fn in_object_frame(pose: &Isometry3<f32>, g: &grasp::solver::Grasp) -> String {
    let local = pose.inverse() * g.pose;
    let t = local.translation.vector * 1e3;
    let closing = local.rotation * Vector3::y();
    format!(
        "TCP ({:+.1}, {:+.1}, {:.1}) mm, closing along {:+.1}°, opening {:.1} mm, quality {:.2}",
        t.x,
        t.y,
        t.z,
        closing.y.atan2(closing.x).to_degrees(),
        g.opening_m * 1e3,
        g.quality
    )
}

/// The grasp `g` on the object at `pose`: approach, close, lift.
fn check_in_world(
    object: &EvalObject,
    config: &GraspConfig,
    pose: Isometry3<f32>,
    g: &grasp::solver::Grasp,
    seed: u64,
    verbose: bool,
) -> Result<(), String> {
    let top = object.scene.table.top_z_m;
    let scene = &object.scene;
    // 1. Approach from above: the true mesh and the table.
    let swept = GripperBody::new(
        &config.gripper,
        g.opening_m,
        0.0,
        config.evaluation.approach_height_m,
    );
    let object_pose: Pose = pose.into();
    for (part, centre, cuboid) in swept.parts() {
        let part_pose: Pose = (g.pose * Translation3::from(centre)).into();
        let hit =
            parry3d::query::intersection_test(&part_pose, cuboid, &object_pose, &object.shape)
                .map_or(true, |i| i.intersecting);
        if hit {
            if verbose {
                eprintln!(
                    "{}: seed {seed}: {}",
                    object.name,
                    approach_account(object, g, part, &part_pose, cuboid, object_pose)
                );
            }
            return Err(format!(
                "approach_hits_object_{}",
                part.name().replace(' ', "_")
            ));
        }
    }
    if GripperBody::new(&config.gripper, g.opening_m, 0.0, 0.0).touches_table(&g.pose, top) {
        return Err("approach_hits_table".into());
    }

    // 2. Close.
    let mut world = World::from_scene(scene).map_err(|e| format!("world_error: {e}"))?;
    world
        .set_object_pose(0, pose)
        .map_err(|e| format!("world_error: {e}"))?;
    world
        .set_gripper(g.pose, g.opening_m.min(world.gripper_model().max_opening_m))
        .map_err(|e| format!("world_error: {e}"))?;
    world.close_gripper().map_err(|f| {
        if verbose {
            eprintln!(
                "{}: seed {seed}: {f} (TCP {:?}, opening {:.1} mm)",
                object.name,
                g.points.tcp,
                g.opening_m * 1000.0
            );
        }
        format!("world_{}", failure_key(&f))
    })?;

    // 3. Lift.
    let lifted = Translation3::new(0.0, 0.0, LIFT_M) * g.pose;
    world
        .move_gripper(lifted)
        .map_err(|e| format!("world_error: {e}"))?;
    let rose = world.object_pose(0).map_or(0.0, |p| p.translation.z - top);
    if world.held() != Some(0) || (rose - LIFT_M).abs() > 0.01 {
        return Err("not_lifted".into());
    }
    Ok(())
}

/// How a gripper part met the object on the way down, for `--verbose`: how deep it entered,
/// and for a finger whether it came down on the side of the object the camera sees (its
/// outline there was measured) or the side away from it (only the top's far edge was seen;
/// the prism assumption of thesis 2.2.3 fills in the rest), and how far the closing axis
/// turns from the view.
fn approach_account(
    object: &EvalObject,
    g: &grasp::solver::Grasp,
    part: Part,
    part_pose: &Pose,
    cuboid: &parry3d::shape::Cuboid,
    object_pose: Pose,
) -> String {
    let depth = parry3d::query::contact(part_pose, cuboid, &object_pose, &object.shape, 0.0)
        .ok()
        .flatten()
        .map(|c| format!("{:.1} mm", -c.dist * 1000.0))
        .unwrap_or_else(|| "an unknown depth".into());
    let mut account = format!(
        "{} enters the object by {depth} on the approach",
        part.name()
    );
    let tip = match part {
        Part::Finger1 => Some(g.points.tip1),
        Part::Finger2 => Some(g.points.tip2),
        Part::Palm => None,
    };
    let [cx, cy, _] = object.scene.camera.translation_m;
    let tcp = g.points.tcp;
    let view = Vector3::new(tcp.x - cx as f32, tcp.y - cy as f32, 0.0);
    let out = tip.map(|t| t - tcp).map(|d| Vector3::new(d.x, d.y, 0.0));
    if let (Some(out), Some(view)) = (
        out.and_then(|o| o.try_normalize(1e-6)),
        view.try_normalize(1e-6),
    ) {
        let side = if out.dot(&view) > 0.0 {
            "away from the camera"
        } else {
            "facing the camera"
        };
        account += &format!(
            ", on the object's side {side} (closing axis {:.0}° from the view direction)",
            out.dot(&view).abs().clamp(0.0, 1.0).acos().to_degrees()
        );
    }
    format!(
        "{account} (TCP [{:.4}, {:.4}, {:.4}], opening {:.1} mm)",
        tcp.x,
        tcp.y,
        tcp.z,
        g.opening_m * 1000.0
    )
}

fn dump_cloud(
    dir: &Path,
    object: &str,
    trial: usize,
    reason: &str,
    points: &[Point3<f32>],
) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let stem: String = object
        .chars()
        .map(|c| if c.is_alphanumeric() { c } else { '_' })
        .collect();
    let file = dir.join(format!("{stem}_{trial:03}_{reason}.pcd"));
    let cloud = cloud_io::PointCloud::unorganized(
        points
            .iter()
            .map(|p| shared_types::PointXYZRGB::new(p.x, p.y, p.z, 0))
            .collect(),
    );
    cloud_io::pcd::write(&file, &cloud, cloud_io::pcd::Encoding::Binary)
        .map_err(|e| format!("{}: {e}", file.display()))
}

/// `OutsideFrictionCone { .. }` → `outside_friction_cone`.
fn failure_key(f: &sim::world::GraspFailure) -> String {
    let debug = format!("{f:?}");
    let name: String = debug.chars().take_while(|c| c.is_alphanumeric()).collect();
    let mut key = String::new();
    for (i, c) in name.chars().enumerate() {
        if c.is_uppercase() {
            if i > 0 {
                key.push('_');
            }
            key.extend(c.to_lowercase());
        } else {
            key.push(c);
        }
    }
    key
}

/// The report as a table.
pub fn render_text(r: &EvalReport) -> String {
    let mut s = format!(
        "grasp-eval: method {}, {} trials per object, seed {}\n",
        r.method, r.trials_per_object, r.seed
    );
    for o in &r.objects {
        s.push_str(&format!(
            "  {:<55} {:>3}/{:<3} {:>5.1}%  grasp {:.2} ms median, {:.2} max\n",
            o.mesh,
            o.successes,
            o.trials,
            o.success_rate * 100.0,
            o.compute_ms_median,
            o.compute_ms_max
        ));
        for (reason, n) in &o.failures {
            s.push_str(&format!("      {n:>3} × {reason}\n"));
        }
        if !o.saved_by_alternative.is_empty() {
            let mut by: Vec<(&String, &usize)> = o.saved_by_alternative.iter().collect();
            // "1", "2", … "10" in order, "none" last.
            by.sort_by_key(|(k, _)| k.parse::<usize>().unwrap_or(usize::MAX));
            let by: Vec<String> = by.iter().map(|(k, n)| format!("{k}: {n}")).collect();
            s.push_str(&format!(
                "      failed grasps an alternative would have saved (k-th next candidate: trials) {}\n",
                by.join(", ")
            ));
        }
    }
    s.push_str(&format!(
        "overall {:.1}%; grasp compute {:.2} ms median, {:.2} ms max\n",
        r.overall_success_rate * 100.0,
        r.compute_ms_median,
        r.compute_ms_max
    ));
    s
}

/// `autodidact bench grasp`: the solver timed on the clouds grasp-eval's trials see, both
/// methods side by side on the same clouds.
#[derive(Debug, Serialize)]
pub struct BenchReport {
    pub clouds: usize,
    pub repeat: usize,
    pub methods: Vec<MethodTimes>,
    /// Median solve time of "thesis" over "improved".
    pub thesis_over_improved: f64,
    /// Median number of points of each object's clouds: the solve time grows with it.
    pub object_points_p50: BTreeMap<String, f64>,
}

#[derive(Debug, Serialize)]
pub struct MethodTimes {
    pub method: &'static str,
    pub total_ms_p50: f64,
    pub total_ms_p99: f64,
    pub total_ms_max: f64,
    /// Median of the per-cloud medians, per stage.
    pub stage_ms_p50: BTreeMap<&'static str, f64>,
    /// Largest per-cloud median over the objects, and which object it was.
    pub worst_object_ms_p50: f64,
    pub worst_object: String,
    /// Median of the per-cloud medians, per object.
    pub object_ms_p50: BTreeMap<String, f64>,
}

pub fn bench_grasp(
    objects: &[String],
    trials: usize,
    repeat: usize,
    seed: u64,
    config: &GraspConfig,
) -> Result<BenchReport, String> {
    if trials == 0 || repeat == 0 {
        return Err("--trials and --repeat must be at least 1".into());
    }
    let loaded = load_objects(objects)?;
    // The clouds first, so both methods time exactly the same input.
    let mut clouds: Vec<(String, Vec<Point3<f32>>, Option<f32>)> = Vec::new();
    for (k, object) in loaded.iter().enumerate() {
        for trial in 0..trials {
            let mut seen = Vec::new();
            if let Ok(view) = see(object, trial_seed(seed, k, trial), &mut seen) {
                clouds.push((object.name.clone(), seen, view.table_z));
            }
        }
    }
    if clouds.is_empty() {
        return Err("perception found none of the objects".into());
    }
    let mut methods = Vec::new();
    for method in [
        grasp::config::Method::Improved,
        grasp::config::Method::Thesis,
    ] {
        let solver = GraspSolver::new(GraspConfig {
            method,
            ..config.clone()
        });
        let mut totals = Vec::new();
        let mut per_cloud: Vec<[f64; 5]> = Vec::new();
        let mut per_object: BTreeMap<String, Vec<f64>> = BTreeMap::new();
        for (name, points, table_z) in &clouds {
            let mut runs: Vec<[f64; 5]> = (0..repeat)
                .map(|_| {
                    let o = solver.solve(&GraspRequest {
                        points,
                        table_z_m: *table_z,
                    });
                    let s = o.stages;
                    [
                        o.compute_ns as f64 / 1e6,
                        s.prepare_ns as f64 / 1e6,
                        s.first_estimate_ns as f64 / 1e6,
                        s.candidates_ns as f64 / 1e6,
                        s.evaluation_ns as f64 / 1e6,
                    ]
                })
                .collect();
            totals.extend(runs.iter().map(|r| r[0]));
            runs.sort_by(|a, b| a[0].total_cmp(&b[0]));
            let med = runs[runs.len() / 2];
            per_object.entry(name.clone()).or_default().push(med[0]);
            per_cloud.push(med);
        }
        totals.sort_by(f64::total_cmp);
        let pct = |q: f64| totals[((totals.len() - 1) as f64 * q).round() as usize];
        let mut stage_ms_p50 = BTreeMap::new();
        for (i, name) in ["prepare", "first_estimate", "candidates", "evaluation"]
            .iter()
            .enumerate()
        {
            let mut v: Vec<f64> = per_cloud.iter().map(|c| c[i + 1]).collect();
            stage_ms_p50.insert(*name, median(&mut v));
        }
        let object_ms_p50: BTreeMap<String, f64> = per_object
            .iter_mut()
            .map(|(n, v)| (n.clone(), median(v)))
            .collect();
        let (worst_object, worst) = object_ms_p50
            .iter()
            .map(|(n, v)| (n.clone(), *v))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or_default();
        methods.push(MethodTimes {
            method: method.name(),
            total_ms_p50: pct(0.5),
            total_ms_p99: pct(0.99),
            total_ms_max: pct(1.0),
            stage_ms_p50,
            worst_object_ms_p50: worst,
            worst_object,
            object_ms_p50,
        });
    }
    let ratio = methods[1].total_ms_p50 / methods[0].total_ms_p50.max(1e-9);
    let mut points: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for (name, cloud, _) in &clouds {
        points
            .entry(name.clone())
            .or_default()
            .push(cloud.len() as f64);
    }
    Ok(BenchReport {
        clouds: clouds.len(),
        repeat,
        methods,
        thesis_over_improved: ratio,
        object_points_p50: points
            .into_iter()
            .map(|(n, mut v)| (n, median(&mut v)))
            .collect(),
    })
}

pub fn render_bench(r: &BenchReport) -> String {
    let mut s = format!(
        "bench grasp: {} clouds × {} solves, one thread\n",
        r.clouds, r.repeat
    );
    for m in &r.methods {
        s.push_str(&format!(
            "  {:<9} total p50 {:.2} ms, p99 {:.2}, max {:.2}; stages p50:",
            m.method, m.total_ms_p50, m.total_ms_p99, m.total_ms_max
        ));
        for (k, v) in &m.stage_ms_p50 {
            s.push_str(&format!(" {k} {v:.2}"));
        }
        s.push_str(&format!(
            "; slowest object {} at {:.2} ms p50\n",
            m.worst_object, m.worst_object_ms_p50
        ));
    }
    s.push_str(&format!(
        "  thesis / improved (p50): {:.2}\n",
        r.thesis_over_improved
    ));
    s.push_str("  per object, p50:   points");
    for m in &r.methods {
        s.push_str(&format!(" {:>9}", m.method));
    }
    s.push('\n');
    for (name, points) in &r.object_points_p50 {
        s.push_str(&format!("    {:<40} {points:>7.0}", short_name(name)));
        for m in &r.methods {
            let ms = m.object_ms_p50.get(name).copied().unwrap_or(f64::NAN);
            s.push_str(&format!(" {ms:>6.2} ms"));
        }
        s.push('\n');
    }
    s
}

/// The file name of a mesh path, or the name as given (a scene's object).
fn short_name(name: &str) -> &str {
    name.rsplit('/').next().unwrap_or(name)
}
