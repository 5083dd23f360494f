//! A run killed with SIGKILL at a random moment and then resumed ends in the same
//! state as a run never interrupted, and leaves a folder whose every file reads
//! (issue "What users look at and rely on": checkpoints).
//!
//! Every file but `timeseries.csv` is written to a temporary name and renamed, and
//! the time series is appended in whole flushed lines, so a kill leaves whole files
//! and at most some rows past the newest checkpoint, which `resume` cuts away.

use plugflow::case::Case;
use plugflow::output::{binary, checkpoint};
use plugflow::run::RunState;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant, SystemTime};

const SETTINGS: &[&str] = &[
    "particles.count=300",
    "time.duration=0.05",
    "output.every=0.002",
    "output.vtk_every=0.01",
    "output.checkpoint_every=0.004",
];

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("plugflow-kill-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn plugflow() -> Command {
    Command::new(env!("CARGO_BIN_EXE_plugflow"))
}

fn run_command(dir: &Path) -> Command {
    let mut command = plugflow();
    command.arg("run").arg("--quiet").arg("--out").arg(dir);
    for s in SETTINGS {
        command.arg("--set").arg(s);
    }
    command
}

/// A delay in [0, `range`), from the clock (printed, to repeat a failure by hand).
fn random_delay(range: Duration) -> Duration {
    let nanos = SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    let mut x = u64::from(nanos) ^ 0x9e37_79b9_7f4a_7c15;
    x ^= x >> 33;
    x = x.wrapping_mul(0xff51_afd7_ed55_8ccd);
    x ^= x >> 33;
    range.mul_f64((x % 10_000) as f64 / 10_000.0)
}

fn final_state(dir: &Path) -> RunState {
    let case_path = dir.join("case.toml");
    let case = Case::load(Some(&case_path), &[]).unwrap();
    let newest = checkpoint::list(dir).unwrap()[0].clone();
    let c = checkpoint::read(&newest, &case.to_toml(), &case_path).unwrap();
    let mut state: RunState = binary::from_bytes(&c.payload).unwrap();
    state.wall_time = 0.0;
    state
}

/// Checks that every file of the folder reads as what its name says.
fn assert_every_file_parses(dir: &Path) {
    let mut folders = vec![dir.to_path_buf()];
    let mut seen = 0;
    while let Some(folder) = folders.pop() {
        for entry in std::fs::read_dir(&folder).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                folders.push(path);
                continue;
            }
            assert_parses(dir, &path);
            seen += 1;
        }
    }
    assert!(seen >= 10, "{seen} files");
}

fn assert_parses(dir: &Path, path: &Path) {
    let name = path.file_name().unwrap().to_string_lossy().to_string();
    assert!(
        !name.starts_with('.'),
        "left-over temporary {}",
        path.display()
    );
    let bytes = std::fs::read(path).unwrap();
    let text = || String::from_utf8(bytes.clone()).unwrap();
    match path.extension().and_then(|e| e.to_str()) {
        Some("toml") => {
            Case::load(Some(path), &[]).unwrap();
        }
        Some("json") => {
            serde_json::from_slice::<serde_json::Value>(&bytes).unwrap();
        }
        Some("csv") => assert_csv(path),
        Some("pvd" | "vtp" | "vtr") => {
            let t = text();
            assert!(
                t.starts_with("<?xml") && t.trim_end().ends_with("</VTKFile>"),
                "{}",
                path.display()
            );
        }
        Some("png") => {
            let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
            let mut reader = decoder.read_info().unwrap();
            let mut buffer = vec![0; reader.output_buffer_size()];
            reader.next_frame(&mut buffer).unwrap();
        }
        Some("ckpt") => {
            let case = Case::load(Some(&dir.join("case.toml")), &[]).unwrap();
            let c = checkpoint::read(path, &case.to_toml(), &dir.join("case.toml")).unwrap();
            binary::from_bytes::<RunState>(&c.payload).unwrap();
        }
        _ => panic!("unexpected file {}", path.display()),
    }
}

/// Every row has the header's number of fields, each empty or a number.
fn assert_csv(path: &Path) {
    let mut reader = csv::Reader::from_path(path).unwrap();
    let columns = reader.headers().unwrap().len();
    for record in reader.records() {
        let record = record.unwrap();
        assert_eq!(record.len(), columns, "{}", path.display());
        for field in record.iter().filter(|f| !f.is_empty()) {
            field
                .parse::<f64>()
                .unwrap_or_else(|_| panic!("{}: {field:?}", path.display()));
        }
    }
}

#[test]
fn run_killed_at_a_random_moment_resumes_to_the_uninterrupted_end() {
    let reference = scratch("reference");
    let status = run_command(&reference).status().unwrap();
    assert!(status.success());

    let killed = scratch("killed");
    let started = Instant::now();
    let mut child = run_command(&killed).spawn().unwrap();
    // Wait for the first checkpoint (the run's start), then kill within about the
    // time the whole run took.
    let reference_time = {
        let s = std::fs::read_to_string(reference.join("summary.json")).unwrap();
        let v: serde_json::Value = serde_json::from_str(&s).unwrap();
        v["wall_time"].as_f64().unwrap()
    };
    while checkpoint::list(&killed).map_or(true, |l| l.is_empty()) {
        assert!(started.elapsed() < Duration::from_secs(60), "no checkpoint");
        std::thread::sleep(Duration::from_millis(5));
    }
    let delay = random_delay(Duration::from_secs_f64(0.8 * reference_time));
    println!("killing after {delay:?} (uninterrupted run: {reference_time:.2} s)");
    std::thread::sleep(delay);
    child.kill().unwrap(); // SIGKILL on Unix
    let killed_status = child.wait().unwrap();
    println!("killed run: {killed_status:?}");

    let resume = plugflow()
        .arg("resume")
        .arg("--quiet")
        .arg(&killed)
        .output()
        .unwrap();
    assert!(
        resume.status.success(),
        "{}",
        String::from_utf8_lossy(&resume.stderr)
    );

    let (a, b) = (final_state(&reference), final_state(&killed));
    assert_eq!(b.simulation.steps, 5000);
    assert!(
        binary::to_bytes(&a).unwrap() == binary::to_bytes(&b).unwrap(),
        "final states differ"
    );
    assert_eq!(
        std::fs::read(reference.join("timeseries.csv")).unwrap(),
        std::fs::read(killed.join("timeseries.csv")).unwrap()
    );
    assert_every_file_parses(&killed);
    let _ = std::fs::remove_dir_all(&reference);
    let _ = std::fs::remove_dir_all(&killed);
}
