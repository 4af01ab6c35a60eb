//! `autodidact install-units` writes units that systemd accepts: `systemd-analyze verify`
//! (Debian's `systemd`) checks every key, the ExecStart binaries and the target's references.

use std::process::Command;

use autodidact_tests::{TempDir, autodidact_json, bin, repo_config_dir};

/// `systemd-analyze`, or `None` (the test skips, unless CI requires it).
fn analyzer() -> Option<&'static str> {
    let found = Command::new("systemd-analyze")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !found {
        assert!(
            std::env::var_os("AUTODIDACT_REQUIRE_SYSTEMD").is_none(),
            "systemd-analyze is missing but AUTODIDACT_REQUIRE_SYSTEMD is set"
        );
        eprintln!("skipped: systemd-analyze not installed (Debian package `systemd`)");
        return None;
    }
    Some("systemd-analyze")
}

fn verify(tool: &str, dir: &std::path::Path, units: &[String]) -> std::process::Output {
    Command::new(tool)
        .args(["verify", "--man=no"])
        .args(units.iter().map(|u| dir.join(u)))
        .output()
        .expect("run systemd-analyze")
}

#[test]
fn installed_units_pass_systemd_analyze_verify() {
    let Some(tool) = analyzer() else { return };
    let dir = TempDir::new("systemd_units");
    let units_dir = dir.path().join("units");
    let bin_dir = bin("autodidact").parent().unwrap().to_path_buf();
    let done = autodidact_json(&[
        "install-units",
        "--unit-dir",
        units_dir.to_str().unwrap(),
        "--bin-dir",
        bin_dir.to_str().unwrap(),
        "--config-dir",
        repo_config_dir().to_str().unwrap(),
        "--json",
    ]);
    let units: Vec<String> = done["units"]
        .as_array()
        .unwrap()
        .iter()
        .map(|u| u.as_str().unwrap().to_string())
        .collect();
    assert_eq!(units.len(), 7, "{done}");
    assert!(units.contains(&"autodidact.target".to_string()));
    assert_eq!(
        done["missing_binaries"].as_array().unwrap().len(),
        0,
        "{done}"
    );
    let o = verify(tool, &units_dir, &units);
    let err = String::from_utf8_lossy(&o.stderr);
    // Unknown keys are only warnings to systemd (exit 0): any output is a failure here.
    assert!(
        o.status.success() && err.trim().is_empty(),
        "systemd-analyze verify: {}\n{err}",
        o.status
    );

    // And the check can fail: a unit whose binary is not there.
    let arm = units_dir.join("autodidact-arm.service");
    let text = std::fs::read_to_string(&arm).unwrap();
    std::fs::write(
        &arm,
        text.replace("autodidact-arm --config", "autodidact-nope --config"),
    )
    .unwrap();
    let o = verify(tool, &units_dir, &["autodidact-arm.service".to_string()]);
    assert!(!o.status.success(), "a missing binary passed verify");
    assert!(String::from_utf8_lossy(&o.stderr).contains("autodidact-nope"));
}
