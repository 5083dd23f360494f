//! `plugflow plot DIR` and `plugflow analyze DIR`: a run's pictures and plug statistics
//! come back from its saved state without re-running it.

use std::path::{Path, PathBuf};
use std::process::Command;

fn plugflow(args: &[&str], dir: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_plugflow"))
        .args(args)
        .arg(dir)
        .output()
        .unwrap()
}

fn finished_run(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("plugflow-inspect-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_plugflow"))
        .args([
            "run",
            "--quiet",
            "--set",
            "particles.count=1500",
            "--set",
            "time.duration=0.05",
        ])
        .args(["--set", "output.vtk_every=0", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    dir
}

#[test]
fn plot_redraws_the_pictures_of_a_finished_run() {
    let dir = finished_run("plot");
    let names = ["snapshots.png", "spacetime.png", "pressure_gradient.png"];
    let before: Vec<Vec<u8>> = names
        .iter()
        .map(|n| std::fs::read(dir.join(n)).unwrap())
        .collect();
    for n in names {
        std::fs::remove_file(dir.join(n)).unwrap();
    }
    let out = plugflow(&["plot"], &dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for (n, b) in names.iter().zip(&before) {
        assert_eq!(
            &std::fs::read(dir.join(n)).unwrap(),
            b,
            "{n} differs from the run's own"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn analyze_recomputes_the_plug_figures_over_a_given_window() {
    let dir = finished_run("analyze");
    let out = plugflow(&["analyze", "--window", "0.01", "0.05"], &dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let printed: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["analysis_window"][0].as_f64(), Some(0.01));
    assert_eq!(summary["plug_velocity"], printed["plug_velocity"]);
    assert!(
        summary["plug_velocity"].as_f64().unwrap() > 0.5,
        "the plug rises"
    );
    // Untouched keys survive.
    assert_eq!(summary["particles"].as_u64(), Some(1500));
    let bad = plugflow(&["analyze", "--window", "0.04", "0.05"], &dir);
    assert_eq!(bad.status.code(), Some(2), "too short a window is refused");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn analyze_with_another_threshold_detects_the_plugs_again() {
    let dir = finished_run("threshold");
    let figures = |args: &[&str]| -> serde_json::Value {
        let out = plugflow(args, &dir);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let own = figures(&["analyze", "--window", "0.0", "0.05"]);
    // The run's own threshold (0.5), replayed from the saved outputs (single precision).
    let same = figures(&["analyze", "--window", "0.0", "0.05", "--threshold", "0.5"]);
    let stricter = figures(&["analyze", "--window", "0.0", "0.05", "--threshold", "0.85"]);
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
    for key in ["plug_velocity", "plug_length", "particles_between_plugs"] {
        let (a, b) = (f(&own, key), f(&same, key));
        assert!(
            (a - b).abs() <= 1e-5 * a.abs().max(1e-3),
            "{key}: {a} vs replayed {b}"
        );
    }
    // A stricter threshold keeps fewer bins: shorter plugs, more particles between them.
    assert!(f(&stricter, "plug_length") < f(&own, "plug_length"));
    assert!(f(&stricter, "particles_between_plugs") > f(&own, "particles_between_plugs"));
    let bad = plugflow(&["analyze", "--threshold", "1.5"], &dir);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("threshold"));
    std::fs::remove_dir_all(&dir).unwrap();
}
