//! `plugflow paper`: the five cases of Table 2 (N and U_g set per case), in parallel,
//! into one table; started again it takes the finished cases as they are.

use std::path::{Path, PathBuf};
use std::process::Command;

fn paper(out: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_plugflow"))
        .args(["paper", "--quiet", "--out"])
        .arg(out)
        .args([
            "--set",
            "time.duration=0.004",
            "--set",
            "output.vtk_every=0",
        ])
        .output()
        .unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("plugflow-paper-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn paper_runs_the_five_cases_into_table_2_and_reuses_them_when_started_again() {
    let out = scratch("table");
    let first = paper(&out);
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let text = std::fs::read_to_string(out.join("table2.csv")).unwrap();
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let expected = [
        ("fig1-n2700", 2700, 2.9),
        ("fig1-n3600", 3600, 2.9),
        ("fig1-n4500", 4500, 2.9),
        ("fig2a-ug2.1", 2700, 2.1),
        ("fig2b-ug3.3", 2700, 3.3),
    ];
    let records: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(records.len(), 5);
    let mut summaries = Vec::new();
    for (record, (label, n, u)) in records.iter().zip(expected) {
        assert_eq!(&record[0], label);
        let bytes = std::fs::read(out.join(label).join("summary.json")).unwrap();
        let s: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
        assert_eq!(s["particles"], n, "{label}");
        assert_eq!(s["superficial_gas_velocity"].as_f64(), Some(u), "{label}");
        let g: f64 = record[13].parse().unwrap();
        assert_eq!(Some(g), s["pressure_gradient"].as_f64(), "{label}");
        summaries.push(bytes);
    }
    let again = paper(&out);
    assert!(again.status.success());
    for ((label, ..), bytes) in expected.iter().zip(&summaries) {
        let now = std::fs::read(out.join(label).join("summary.json")).unwrap();
        assert_eq!(&now, bytes, "{label}: a finished case is not run again");
    }
    assert_eq!(
        std::fs::read_to_string(out.join("table2.csv")).unwrap(),
        text
    );
    let _ = std::fs::remove_dir_all(&out);
}
