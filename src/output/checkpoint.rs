//! Checkpoint files: `checkpoints/step-NNNNNNNNNNNN.ckpt` in the run folder.
//!
//! A checkpoint is a text header, the resolved case (TOML) and a binary payload
//! ([`super::binary`]; the run layer decides what it holds):
//!
//! ```text
//! plugflow checkpoint
//! format 2
//! step 12345
//! case 2210 bytes
//! payload 1048576 bytes
//! fnv1a64 0123456789abcdef      <- of the case text followed by the payload
//! <case TOML><payload>
//! ```
//!
//! Each file is written whole and renamed into place ([`super::write_atomic`]), so a
//! run killed at any moment leaves only complete checkpoints; the reader still
//! refuses a file that is truncated, damaged, of another format version or of
//! another case, saying which.

use super::write_atomic;
use std::path::{Path, PathBuf};

/// Format version written and read by this build.
/// 2: the simulation state holds the contact solve's impulses (`None` without it).
/// 3: particles carry their angular velocity `omega`; the contact solve's impulses
/// are normal and tangential; the tallies hold the walls' impulses.
/// 4: the sleeping islands keep each sleeper's forcing along z (in the slice 0), and
/// the 3-D stepper holds its islands.
/// 5: a 3-D contact's kept impulses include its rolling resistance's (warm start).
/// 6: a 3-D run's output interval sums its floor's axial impulse (the time series'
/// `floor_force`, for closed pipes).
pub const FORMAT_VERSION: u32 = 6;
/// Checkpoints kept in a run folder (the newest ones).
pub const KEPT: usize = 2;
const MAGIC: &str = "plugflow checkpoint";
const FOLDER: &str = "checkpoints";
const EXTENSION: &str = "ckpt";

/// Why a checkpoint cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("no checkpoint in {0} (the run stopped before its first one; start it again with `plugflow run --overwrite`)")]
    Missing(PathBuf),
    #[error("checkpoint {path} is truncated: {found} of {expected} bytes")]
    Truncated {
        path: PathBuf,
        expected: usize,
        found: usize,
    },
    #[error("checkpoint {path} is corrupted: {reason}")]
    Corrupted { path: PathBuf, reason: String },
    #[error("checkpoint {path} has format version {found}; this plugflow reads version {FORMAT_VERSION}")]
    Version { path: PathBuf, found: u32 },
    #[error(
        "checkpoint {path} is of another case than {case_file} (first difference: {difference})"
    )]
    OtherCase {
        path: PathBuf,
        case_file: PathBuf,
        difference: String,
    },
    #[error("reading checkpoint {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// A checkpoint read back whole and checked against its checksum.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    /// The resolved case, as TOML.
    pub case: String,
    /// Steps taken when it was written.
    pub step: u64,
    /// The run's state, encoded with [`super::binary`].
    pub payload: Vec<u8>,
}

/// FNV-1a, 64 bits (Fowler, Noll & Vo): `h = (h ^ byte) * 0x100000001b3` from
/// `0xcbf29ce484222325`. Not cryptographic; it catches damaged bytes.
///
/// ```
/// use plugflow::output::checkpoint::fnv1a64;
/// assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
/// assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
/// ```
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    fnv1a64_continue(0xcbf2_9ce4_8422_2325, bytes)
}

fn fnv1a64_continue(mut hash: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        hash ^= u64::from(b);
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    hash
}

fn checksum(case: &[u8], payload: &[u8]) -> u64 {
    fnv1a64_continue(fnv1a64(case), payload)
}

/// The bytes of a checkpoint file.
pub fn encode(checkpoint: &Checkpoint) -> Vec<u8> {
    let case = checkpoint.case.as_bytes();
    let header = format!(
        "{MAGIC}\nformat {FORMAT_VERSION}\nstep {}\ncase {} bytes\npayload {} bytes\nfnv1a64 {:016x}\n",
        checkpoint.step,
        case.len(),
        checkpoint.payload.len(),
        checksum(case, &checkpoint.payload)
    );
    let mut bytes = Vec::with_capacity(header.len() + case.len() + checkpoint.payload.len());
    bytes.extend_from_slice(header.as_bytes());
    bytes.extend_from_slice(case);
    bytes.extend_from_slice(&checkpoint.payload);
    bytes
}

/// Reads the header lines one at a time.
struct HeaderReader<'a> {
    path: &'a Path,
    rest: &'a [u8],
    total: usize,
}

impl HeaderReader<'_> {
    fn corrupted(&self, reason: impl Into<String>) -> CheckpointError {
        CheckpointError::Corrupted {
            path: self.path.to_path_buf(),
            reason: reason.into(),
        }
    }

    /// The next line; a file that ends inside the header is truncated.
    fn line(&mut self) -> Result<&str, CheckpointError> {
        let Some(end) = self.rest.iter().take(200).position(|&b| b == b'\n') else {
            return Err(if self.rest.len() < 200 {
                CheckpointError::Truncated {
                    path: self.path.to_path_buf(),
                    expected: self.total + 1,
                    found: self.total,
                }
            } else {
                self.corrupted("header line too long")
            });
        };
        let (line, rest) = self.rest.split_at(end);
        self.rest = &rest[1..];
        std::str::from_utf8(line).map_err(|_| self.corrupted("header is not text"))
    }

    /// A line `key value [unit]`, its value parsed.
    fn field<T: std::str::FromStr>(&mut self, key: &str, unit: &str) -> Result<T, CheckpointError> {
        let line = self.line()?.to_string();
        let value = line
            .strip_prefix(key)
            .and_then(|s| s.strip_prefix(' '))
            .map(|s| s.strip_suffix(unit).unwrap_or(s).trim());
        value
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| self.corrupted(format!("header line {line:?}, expected `{key} ...`")))
    }
}

/// Reads back a checkpoint's bytes, refusing any that are not whole and intact.
pub fn decode(path: &Path, bytes: &[u8]) -> Result<Checkpoint, CheckpointError> {
    let mut header = HeaderReader {
        path,
        rest: bytes,
        total: bytes.len(),
    };
    if header.line()? != MAGIC {
        return Err(header.corrupted("not a plugflow checkpoint"));
    }
    let version: u32 = header.field("format", "")?;
    if version != FORMAT_VERSION {
        return Err(CheckpointError::Version {
            path: path.to_path_buf(),
            found: version,
        });
    }
    let step: u64 = header.field("step", "")?;
    let case_len: usize = header.field("case", "bytes")?;
    let payload_len: usize = header.field("payload", "bytes")?;
    let stored = header.line()?.to_string();
    let stored = stored
        .strip_prefix("fnv1a64 ")
        .and_then(|h| u64::from_str_radix(h, 16).ok())
        .ok_or_else(|| header.corrupted(format!("checksum line {stored:?}")))?;
    let body = header.rest;
    let expected = case_len.saturating_add(payload_len);
    if body.len() < expected {
        return Err(CheckpointError::Truncated {
            path: path.to_path_buf(),
            expected: bytes.len() - body.len() + expected,
            found: bytes.len(),
        });
    }
    if body.len() > expected {
        return Err(header.corrupted(format!("{} bytes past the end", body.len() - expected)));
    }
    let (case, payload) = body.split_at(case_len);
    let computed = checksum(case, payload);
    if computed != stored {
        return Err(header.corrupted(format!(
            "checksum {computed:016x} does not match the stored {stored:016x}"
        )));
    }
    let case =
        String::from_utf8(case.to_vec()).map_err(|_| header.corrupted("case is not text"))?;
    Ok(Checkpoint {
        case,
        step,
        payload: payload.to_vec(),
    })
}

/// The checkpoint folder of a run folder.
pub fn folder(run_dir: &Path) -> PathBuf {
    run_dir.join(FOLDER)
}

/// Writes a checkpoint into `run_dir/checkpoints/` and removes all but the newest
/// [`KEPT`]. Returns its path.
pub fn save(run_dir: &Path, checkpoint: &Checkpoint) -> std::io::Result<PathBuf> {
    let dir = folder(run_dir);
    std::fs::create_dir_all(&dir)?;
    let path = dir.join(format!("step-{:012}.{EXTENSION}", checkpoint.step));
    write_atomic(&path, &encode(checkpoint))?;
    for old in list(run_dir)?.into_iter().skip(KEPT) {
        std::fs::remove_file(old)?;
    }
    Ok(path)
}

/// Removes every checkpoint of a run folder (a new run replacing an old one must
/// not leave the old run's checkpoints for `resume` to find).
pub fn remove_all(run_dir: &Path) -> std::io::Result<()> {
    for path in list(run_dir)? {
        std::fs::remove_file(path)?;
    }
    Ok(())
}

/// The checkpoint files of a run folder, newest (highest step) first.
pub fn list(run_dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let dir = folder(run_dir);
    if !dir.exists() {
        return Ok(Vec::new());
    }
    let mut found: Vec<(u64, PathBuf)> = Vec::new();
    for entry in std::fs::read_dir(&dir)? {
        let path = entry?.path();
        let step = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| n.strip_prefix("step-"))
            .and_then(|n| n.strip_suffix(&format!(".{EXTENSION}")))
            .and_then(|n| n.parse::<u64>().ok());
        if let Some(step) = step {
            found.push((step, path));
        }
    }
    found.sort_by_key(|f| std::cmp::Reverse(f.0));
    Ok(found.into_iter().map(|(_, p)| p).collect())
}

/// Reads and checks one checkpoint file, and that it is of the case `case_toml`
/// (the resolved text of `case_file`).
pub fn read(path: &Path, case_toml: &str, case_file: &Path) -> Result<Checkpoint, CheckpointError> {
    let bytes = std::fs::read(path).map_err(|source| CheckpointError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let checkpoint = decode(path, &bytes)?;
    if let Some(difference) = first_difference(&checkpoint.case, case_toml) {
        return Err(CheckpointError::OtherCase {
            path: path.to_path_buf(),
            case_file: case_file.to_path_buf(),
            difference,
        });
    }
    Ok(checkpoint)
}

/// The first line where two case texts differ, as "checkpoint `a`, case file `b`".
fn first_difference(checkpoint: &str, case: &str) -> Option<String> {
    if checkpoint == case {
        return None;
    }
    let (mut a, mut b) = (checkpoint.lines(), case.lines());
    let mut section = String::new();
    loop {
        match (a.next(), b.next()) {
            (Some(x), Some(y)) if x == y => {
                if x.starts_with('[') {
                    section = x.to_string();
                }
            }
            (x, y) => {
                return Some(format!(
                    "in {section}: checkpoint `{}`, case file `{}`",
                    x.unwrap_or("(end)"),
                    y.unwrap_or("(end)")
                ))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Checkpoint {
        Checkpoint {
            case: "[time]\nstep = 1e-5\n".into(),
            step: 42,
            payload: (0..=255u8).collect(),
        }
    }

    #[test]
    fn encoded_checkpoint_decodes_to_itself() {
        let c = sample();
        assert_eq!(decode(Path::new("c"), &encode(&c)).unwrap(), c);
    }

    #[test]
    fn every_truncation_is_refused_as_truncated() {
        let bytes = encode(&sample());
        for cut in [0, 10, 30, bytes.len() / 2, bytes.len() - 1] {
            let e = decode(Path::new("c"), &bytes[..cut]).unwrap_err();
            assert!(
                matches!(e, CheckpointError::Truncated { .. }),
                "cut {cut}: {e}"
            );
        }
    }

    #[test]
    fn a_flipped_body_byte_is_refused_as_corrupted() {
        let mut bytes = encode(&sample());
        let k = bytes.len() - 7;
        bytes[k] ^= 0x10;
        let e = decode(Path::new("c"), &bytes).unwrap_err();
        assert!(matches!(e, CheckpointError::Corrupted { .. }), "{e}");
    }

    #[test]
    fn another_version_is_refused_as_such() {
        let text = encode(&sample());
        let this = format!("format {FORMAT_VERSION}");
        let other = String::from_utf8_lossy(&text).replacen(&this, "format 7", 1);
        let e = decode(Path::new("c"), other.as_bytes()).unwrap_err();
        assert!(
            matches!(e, CheckpointError::Version { found: 7, .. }),
            "{e}"
        );
    }

    #[test]
    fn case_difference_names_section_and_line() {
        let d = first_difference("[time]\nstep = 1\n", "[time]\nstep = 2\n").unwrap();
        assert!(d.contains("[time]") && d.contains("step = 2"), "{d}");
    }
}
