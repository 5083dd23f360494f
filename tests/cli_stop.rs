//! Ctrl-C (SIGINT) stops a run, of the slice or in 3-D, at the next step with a
//! checkpoint of that step (exit status 130), and `plugflow resume` then ends exactly
//! as the run never stopped; a sweep stopped the same way continues when started
//! again.

use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::{Duration, Instant};

/// A coupled case of 300 particles over 0.2 s whose only periodic checkpoint is the
/// final one, so that a checkpoint before the end can only come from the stop.
const SETTINGS: [&str; 10] = [
    "--set",
    "particles.count=300",
    "--set",
    "time.duration=0.2",
    "--set",
    "output.vtk_every=0",
    "--set",
    "output.checkpoint_every=0",
    "--set",
    "output.every=0.002",
];

fn plugflow() -> Command {
    Command::new(env!("CARGO_BIN_EXE_plugflow"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("plugflow-stop-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn rows(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("timeseries.csv")).map_or(0, |t| t.lines().count())
}

/// Waits until every folder has `rows` time-series lines, then sends SIGINT.
fn interrupt_after(child: &mut Child, dirs: &[PathBuf], lines: usize) {
    let started = Instant::now();
    while dirs.iter().any(|d| rows(d) < lines) {
        assert!(
            child.try_wait().unwrap().is_none(),
            "ended before the interrupt"
        );
        assert!(started.elapsed() < Duration::from_secs(120), "no progress");
        std::thread::sleep(Duration::from_millis(2));
    }
    // SAFETY: kill(2) with the pid of our own child and a valid signal number.
    let sent = unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) };
    assert_eq!(sent, 0);
}

fn summary_physics(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let mut s: serde_json::Value = serde_json::from_str(&text).unwrap();
    let map = s.as_object_mut().unwrap();
    map.remove("wall_time");
    map.remove("particle_steps_per_second");
    map.remove("wall_seconds_per_simulated_second");
    s
}

fn checkpoints(dir: &Path) -> Vec<PathBuf> {
    plugflow::output::checkpoint::list(dir).unwrap()
}

#[test]
fn ctrl_c_saves_a_checkpoint_of_the_step_and_resume_ends_as_if_never_stopped() {
    stop_and_resume("slice", &SETTINGS, "step-000000020000.ckpt", 20);
}

/// 3000 spheres in a 0.1 m round pipe over 10 ms, a row every 0.2 ms, no periodic
/// checkpoint.
const SETTINGS_3D: [&str; 16] = [
    "--set",
    "pipe.shape=round",
    "--set",
    "pipe.height=0.1",
    "--set",
    "grid.ny=5",
    "--set",
    "particles.count=3000",
    "--set",
    "time.duration=0.01",
    "--set",
    "output.vtk_every=0",
    "--set",
    "output.checkpoint_every=0",
    "--set",
    "output.every=0.0002",
];

#[test]
fn ctrl_c_stops_a_3d_run_with_a_checkpoint_and_resume_ends_as_if_never_stopped() {
    stop_and_resume("3d", &SETTINGS_3D, "step-000000001000.ckpt", 10);
}

/// Runs `settings` whole, and again stopped with SIGINT after `rows` time-series
/// lines and resumed: the same time series and summary. `end` names the last step's
/// checkpoint, which the stop's must not be.
fn stop_and_resume(name: &str, settings: &[&str], end: &str, rows: usize) {
    let reference = scratch(&format!("{name}-reference"));
    let status = plugflow()
        .args(["run", "--quiet", "--out"])
        .arg(&reference)
        .args(settings)
        .status()
        .unwrap();
    assert!(status.success());

    let stopped = scratch(&format!("{name}-stopped"));
    let mut child = plugflow()
        .args(["run", "--quiet", "--out"])
        .arg(&stopped)
        .args(settings)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    interrupt_after(&mut child, std::slice::from_ref(&stopped), rows);
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("plugflow resume"), "{stderr}");
    assert!(!stopped.join("summary.json").exists());
    let saved = checkpoints(&stopped);
    assert_eq!(saved.len(), 1, "the stop's checkpoint alone");
    let file = saved[0].file_name().unwrap().to_string_lossy().to_string();
    assert_ne!(file, end, "a checkpoint before the end");

    let resume = plugflow()
        .args(["resume", "--quiet"])
        .arg(&stopped)
        .output()
        .unwrap();
    assert!(
        resume.status.success(),
        "{}",
        String::from_utf8_lossy(&resume.stderr)
    );
    assert_eq!(
        std::fs::read(reference.join("timeseries.csv")).unwrap(),
        std::fs::read(stopped.join("timeseries.csv")).unwrap()
    );
    assert_eq!(summary_physics(&reference), summary_physics(&stopped));
    let _ = std::fs::remove_dir_all(&reference);
    let _ = std::fs::remove_dir_all(&stopped);
}

#[test]
fn a_sweep_stopped_with_ctrl_c_goes_on_when_started_again() {
    let out = scratch("sweep");
    let sweep = || {
        let mut command = plugflow();
        command
            .args(["sweep", "--quiet", "--jobs", "2", "--out"])
            .arg(&out)
            .args(SETTINGS)
            .args(["--vary", "particles.restitution=0.8,0.9"]);
        command
    };
    let labels = ["particles.restitution=0.8", "particles.restitution=0.9"];
    let dirs = labels.map(|l| out.join(l));
    let mut child = sweep()
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    interrupt_after(&mut child, &dirs, 20);
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("run the same command again"), "{stderr}");
    let table = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert_eq!(table.matches(",stopped,").count(), 2, "{table}");
    for dir in &dirs {
        assert_eq!(checkpoints(dir).len(), 1);
        assert!(!dir.join("summary.json").exists());
    }

    let again = sweep().output().unwrap();
    assert!(
        again.status.success(),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    let table = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert_eq!(table.matches(",resumed,").count(), 2, "{table}");
    let lone = scratch("sweep-lone");
    let status = plugflow()
        .args(["run", "--quiet", "--out"])
        .arg(&lone)
        .args(SETTINGS)
        .args(["--set", labels[1]])
        .status()
        .unwrap();
    assert!(status.success());
    assert_eq!(
        std::fs::read(lone.join("timeseries.csv")).unwrap(),
        std::fs::read(dirs[1].join("timeseries.csv")).unwrap()
    );
    assert_eq!(summary_physics(&lone), summary_physics(&dirs[1]));
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&lone);
}
