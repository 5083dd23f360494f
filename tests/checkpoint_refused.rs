//! `plugflow resume` refuses a checkpoint it cannot trust: each kind of damage with
//! its own message, exit status 2, and the run folder left byte for byte as it was
//! (issue "What users look at and rely on": checkpoints).

use plugflow::case::Case;
use plugflow::output::checkpoint;
use plugflow::run::{self, RunOptions};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("plugflow-refused-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn case(restitution: &str) -> Case {
    let set: Vec<String> = [
        "particles.count=300",
        "time.duration=0.02",
        "output.every=0.002",
        "output.vtk_every=0.01",
        "output.checkpoint_every=0.004",
        &format!("particles.restitution={restitution}"),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    Case::from_toml_with_overrides("", &set).unwrap()
}

/// A run stopped half-way (so an accepted resume would change the folder), with
/// only its newest checkpoint left (so there is nothing older to fall back on).
fn stopped_run(name: &str, restitution: &str) -> PathBuf {
    let dir = scratch(name);
    let options = RunOptions {
        dir: dir.clone(),
        overwrite: false,
        progress: false,
        threads: 1,
    };
    run::run_until(&case(restitution), &options, 1000).unwrap();
    for old in checkpoint::list(&dir).unwrap().into_iter().skip(1) {
        std::fs::remove_file(old).unwrap();
    }
    dir
}

fn newest(dir: &Path) -> PathBuf {
    checkpoint::list(dir).unwrap()[0].clone()
}

/// Every file of a folder with its bytes.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut files = BTreeMap::new();
    let mut folders = vec![dir.to_path_buf()];
    while let Some(folder) = folders.pop() {
        for entry in std::fs::read_dir(&folder).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                folders.push(path);
            } else {
                files.insert(path.clone(), std::fs::read(&path).unwrap());
            }
        }
    }
    files
}

fn copy_folder(from: &Path, to: &Path) {
    let _ = std::fs::remove_dir_all(to);
    for (path, bytes) in snapshot(from) {
        let target = to.join(path.strip_prefix(from).unwrap());
        std::fs::create_dir_all(target.parent().unwrap()).unwrap();
        std::fs::write(target, bytes).unwrap();
    }
}

/// Resumes `dir`; asserts status 2, `message` in stderr, no panic, nothing changed.
fn assert_refused(dir: &Path, message: &str) {
    let before = snapshot(dir);
    let out = Command::new(env!("CARGO_BIN_EXE_plugflow"))
        .arg("resume")
        .arg("--quiet")
        .arg(dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{message}: {stderr}");
    assert!(
        stderr.contains(message),
        "expected {message:?} in: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    let after = snapshot(dir);
    assert_eq!(
        before.keys().collect::<Vec<_>>(),
        after.keys().collect::<Vec<_>>(),
        "{message}: files added or removed"
    );
    for (path, bytes) in &before {
        assert!(
            bytes == &after[path],
            "{message}: {} changed",
            path.display()
        );
    }
}

#[test]
fn each_kind_of_damaged_checkpoint_is_refused_and_the_folder_left_unchanged() {
    let base = stopped_run("base", "0.9");
    let other = stopped_run("other", "0.8");
    let damaged = |kind: &str, damage: &dyn Fn(&Path)| {
        let dir = scratch(kind);
        copy_folder(&base, &dir);
        damage(&newest(&dir));
        dir
    };

    let truncated = damaged("truncated", &|p| {
        let bytes = std::fs::read(p).unwrap();
        std::fs::write(p, &bytes[..bytes.len() / 2]).unwrap();
    });
    assert_refused(&truncated, "is truncated");

    let flipped = damaged("flipped", &|p| {
        let mut bytes = std::fs::read(p).unwrap();
        let k = bytes.len() - bytes.len() / 3;
        bytes[k] ^= 0x04;
        std::fs::write(p, bytes).unwrap();
    });
    assert_refused(&flipped, "is corrupted: checksum");

    let version = damaged("version", &|p| {
        let mut bytes = std::fs::read(p).unwrap();
        let this = format!("format {}\n", checkpoint::FORMAT_VERSION);
        let at = bytes.windows(9).position(|w| w == this.as_bytes()).unwrap();
        bytes[at + 7] = b'9';
        std::fs::write(p, bytes).unwrap();
    });
    assert_refused(&version, "has format version 9");

    // The checkpoint of a run with another restitution coefficient.
    let other_case = damaged("other-case", &|p| {
        std::fs::copy(newest(&other), p).unwrap();
    });
    assert_refused(&other_case, "is of another case");
    assert_refused(&other_case, "restitution = 0.8");

    let none = damaged("none", &|p| std::fs::remove_file(p).unwrap());
    assert_refused(&none, "no checkpoint");

    // A time series cut shorter than the checkpoint's rows cannot be continued.
    let short = damaged("short-series", &|_| {});
    let series = short.join("timeseries.csv");
    let bytes = std::fs::read(&series).unwrap();
    std::fs::write(&series, &bytes[..bytes.len() - 10]).unwrap();
    assert_refused(&short, "does not fit the checkpoint");

    // The undamaged copy is accepted (the refusals above are for the damage alone).
    let good = damaged("good", &|_| {});
    let status = Command::new(env!("CARGO_BIN_EXE_plugflow"))
        .args(["resume", "--quiet"])
        .arg(&good)
        .status()
        .unwrap();
    assert!(status.success());
    assert!(good.join("summary.json").exists());

    for dir in [
        base, other, truncated, flipped, version, other_case, none, short, good,
    ] {
        let _ = std::fs::remove_dir_all(dir);
    }
}
