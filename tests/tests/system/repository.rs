//! The repository keeps its promises: CI runs the README's test command, shipped configs load.

use std::path::Path;

fn repo() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

/// The command in the first ```sh block after `heading`.
fn readme_command(readme: &str, heading: &str) -> String {
    let after = &readme[readme
        .find(heading)
        .unwrap_or_else(|| panic!("README lacks {heading:?}"))..];
    let block = &after[after.find("```sh\n").expect("sh block") + 6..];
    block[..block.find("```").unwrap()].trim().to_string()
}

#[test]
fn ci_runs_the_readme_test_command() {
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let ci = std::fs::read_to_string(repo().join(".ci/run")).unwrap();
    let test_command = readme_command(&readme, "Run all tests");
    assert!(
        ci.lines().any(|l| l.trim() == test_command),
        ".ci/run does not run the README's test command {test_command:?}"
    );
    let main_command = readme_command(&readme, "Run the system");
    assert!(main_command.contains("autodidact run"), "{main_command}");
}

#[test]
fn shipped_configs_load_and_validate() {
    let dir = repo().join("config");
    let capture: shared_types::config::CaptureConfig =
        shared_types::config::load(&dir.join("capture.toml")).unwrap();
    assert_eq!(capture.service, shared_types::services::CAMERA_POINTS);
    // The shipped extrinsics are the documented defaults.
    assert_eq!(
        capture.extrinsics,
        shared_types::config::Extrinsics::default()
    );
    transport::load_config(&dir.join("transport.toml"), None).unwrap();
    // The shipped perception config is the documented defaults.
    let perception: perception::config::PerceptionConfig =
        shared_types::config::load(&dir.join("perception.toml")).unwrap();
    assert_eq!(perception, perception::config::PerceptionConfig::default());
    let grasp: grasp::config::GraspConfig =
        shared_types::config::load(&dir.join("grasp.toml")).unwrap();
    assert_eq!(grasp, grasp::config::GraspConfig::default());
    let sim: schunk::emulator::config::SimConfig =
        shared_types::config::load(&dir.join("schunk-sim.toml")).unwrap();
    assert_eq!(sim, schunk::emulator::config::SimConfig::default());
}
