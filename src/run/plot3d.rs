//! The pictures of a 3-D run, drawn from its own files (`particles.pvd` with the
//! spheres' frames, `timeseries.csv`), so that `plugflow plot` redraws them at any
//! time: a side view of the pipe at several moments (the spheres projected along `z`,
//! the nearest drawn last, coloured by axial velocity), cross-sections of the last
//! frame, the space-time diagram of the cross-section solids fraction (exact spherical
//! segments per bin, [`crate::analysis::plugs`]; at every output from
//! `solids_profile.csv` when the run wrote it, else at the frames) and G against time.

use std::path::Path;

use super::{io_error, RunError};
use crate::analysis::plugs::{PlugDetector, PlugSettings};
use crate::case::Case;
use crate::output::pictures::{
    cross_sections_png, horizontal_snapshot_png, line_plot_png, snapshot_png, space_time_png,
    Curve, SectionFrame, SnapshotFrame, SpaceTime,
};
use crate::output::vtk::{read_pvd, read_spheres_vtp, SpheresRead};

/// Side views drawn.
const VIEWS: usize = 6;
/// Cross-sections drawn (slabs one diameter thick, evenly along the pipe).
const SECTIONS: usize = 5;

/// Draws `snapshots.png`, `cross_sections.png`, `spacetime.png` and
/// `pressure_gradient.png` into the run folder `dir` of the 3-D case `case`.
pub fn plot3d(dir: &Path, case: &Case) -> Result<(), RunError> {
    let pvd_path = dir.join("particles.pvd");
    let pvd = if pvd_path.exists() {
        read_pvd(&pvd_path).map_err(io_error(&pvd_path))?
    } else {
        crate::output::vtk::PvdCollection::new() // a run without ParaView frames
    };
    let pipe = crate::case::build::pipe3(case);
    let d = case.particles.diameter;
    let mut detector = PlugDetector::for_spheres(
        pipe.cross_section(),
        pipe.height,
        d,
        PlugSettings::for_particle_diameter(d),
    )
    .map_err(|e| picture_error(dir, e))?;
    let (mut times, mut profiles) = (Vec::new(), Vec::new());
    let views = view_frames(pvd.entries.len());
    let mut kept: Vec<(f64, SpheresRead)> = Vec::new();
    for (k, entry) in pvd.entries.iter().enumerate() {
        let path = dir.join(&entry.file);
        let frame = read_spheres_vtp(&path).map_err(io_error(&path))?;
        let y: Vec<f64> = frame.position.iter().map(|p| p[1]).collect();
        detector.update_profile(&y);
        profiles.extend_from_slice(detector.profile());
        times.push(entry.time);
        if views.contains(&k) {
            kept.push((entry.time, frame));
        }
    }
    let fail = |e| picture_error(dir, e);
    if let Some((_, last)) = kept.last() {
        side_views(dir, &kept, case).map_err(fail)?;
        sections(dir, last, case, pipe.shape == crate::pipe3d::Shape::Round).map_err(fail)?;
    }
    if let Some((output_times, output_profiles)) = read_profiles(dir)? {
        (times, profiles) = (output_times, output_profiles);
    }
    if times.len() >= 2 {
        let diagram = SpaceTime {
            profiles: &profiles,
            times: &times,
            bin_height: detector.bin_height(),
            pipe_height: pipe.height,
            line: None,
        };
        space_time_png(&dir.join("spacetime.png"), &diagram, 1000, 600).map_err(fail)?;
    }
    slug_pictures(dir, pipe.height)?;
    pressure_gradient(dir)
}

/// The cross-section solids fraction of each output, for the space-time diagram:
/// `solids_profile.csv`, one row per output (`time`, then each bin from `y = 0` up).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Profiles {
    text: String,
}

/// The file [`Profiles`] writes.
const PROFILES: &str = "solids_profile.csv";

impl Profiles {
    /// One output's profile (bins of one diameter).
    pub fn add(&mut self, time: f64, profile: &[f64]) {
        use std::fmt::Write as _;
        if self.text.is_empty() {
            self.text.push_str("time");
            for b in 0..profile.len() {
                let _ = write!(self.text, ",bin_{b}");
            }
            self.text.push('\n');
        }
        let _ = write!(self.text, "{time}");
        for value in profile {
            let _ = write!(self.text, ",{value:.6}");
        }
        self.text.push('\n');
    }

    /// Rewrites the file (atomically) with every profile so far.
    pub fn write(&self, dir: &Path) -> Result<(), RunError> {
        if self.text.is_empty() {
            return Ok(());
        }
        let path = dir.join(PROFILES);
        crate::output::write_atomic(&path, self.text.as_bytes()).map_err(io_error(&path))
    }
}

/// Times and the profiles one after the other.
type ProfileSeries = (Vec<f64>, Vec<f64>);

/// The profiles of `solids_profile.csv`, if the run wrote one.
fn read_profiles(dir: &Path) -> Result<Option<ProfileSeries>, RunError> {
    let path = dir.join(PROFILES);
    if !path.exists() {
        return Ok(None);
    }
    let bad = |e: &dyn std::fmt::Display| io_error(&path)(std::io::Error::other(e.to_string()));
    let mut reader = csv::Reader::from_path(&path).map_err(|e| bad(&e))?;
    let (mut times, mut profiles) = (Vec::new(), Vec::new());
    for record in reader.records() {
        let record = record.map_err(|e| bad(&e))?;
        let mut values = record.iter().map(|v| v.parse::<f64>());
        let time = values.next().transpose().map_err(|e| bad(&e))?;
        times.push(time.ok_or_else(|| bad(&"an empty row"))?);
        for value in values {
            profiles.push(value.map_err(|e| bad(&e))?);
        }
    }
    Ok(Some((times, profiles)))
}

/// Indices of the frames of the side views: up to [`VIEWS`], evenly over the run,
/// the last included.
fn view_frames(count: usize) -> Vec<usize> {
    if count == 0 {
        return Vec::new();
    }
    let views = VIEWS.min(count);
    (1..=views)
        .map(|k| ((k * (count - 1)) as f64 / views as f64).round() as usize)
        .collect()
}

fn side_views(
    dir: &Path,
    frames: &[(f64, SpheresRead)],
    case: &Case,
) -> Result<(), crate::output::pictures::PictureError> {
    // Far spheres first (smallest z), so that the near ones cover them.
    let columns: Vec<[Vec<f64>; 3]> = frames
        .iter()
        .map(|(_, f)| {
            let mut order: Vec<usize> = (0..f.position.len()).collect();
            order.sort_by(|&a, &b| f.position[a][2].total_cmp(&f.position[b][2]));
            let pick = |c: usize, v: &[[f64; 3]]| order.iter().map(|&k| v[k][c]).collect();
            [
                pick(0, &f.position),
                pick(1, &f.position),
                pick(1, &f.velocity),
            ]
        })
        .collect();
    let views: Vec<SnapshotFrame> = frames
        .iter()
        .zip(&columns)
        .map(|((time, _), [x, y, vy])| SnapshotFrame {
            time: *time,
            x,
            y,
            vy,
        })
        .collect();
    let (w, h, d) = (case.pipe.width, case.pipe.height, case.particles.diameter);
    let path = dir.join("snapshots.png");
    if case.pipe.inclination >= super::three_d::SLUG_INCLINATION {
        // Lying along the pipe: the axis across the picture, the frames stacked.
        horizontal_snapshot_png(&path, &views, w, h, d, 1400)?;
    } else {
        snapshot_png(&path, &views, w, h, d, 900)?;
    }
    Ok(())
}

fn sections(
    dir: &Path,
    frame: &SpheresRead,
    case: &Case,
    round: bool,
) -> Result<(), crate::output::pictures::PictureError> {
    let (w, h, d) = (case.pipe.width, case.pipe.height, case.particles.diameter);
    let slabs: Vec<(String, [Vec<f64>; 3])> = (0..SECTIONS)
        .map(|k| {
            let centre = (k as f64 + 0.5) * h / SECTIONS as f64;
            let near = |p: &[f64; 3]| {
                let gap = (p[1] - centre).rem_euclid(h);
                gap.min(h - gap) < 0.5 * d
            };
            let inside: Vec<usize> = (0..frame.position.len())
                .filter(|&k| near(&frame.position[k]))
                .collect();
            let pick = |v: &[[f64; 3]], c: usize| inside.iter().map(|&k| v[k][c]).collect();
            let columns = [
                pick(&frame.position, 0),
                pick(&frame.position, 2),
                pick(&frame.velocity, 1),
            ];
            (format!("y = {centre:.3} m"), columns)
        })
        .collect();
    let panels: Vec<SectionFrame> = slabs
        .iter()
        .map(|(label, [x, z, vy])| SectionFrame { label, x, z, vy })
        .collect();
    cross_sections_png(&dir.join("cross_sections.png"), &panels, w, round, d, 300)?;
    Ok(())
}

/// `pressure_gradient.png`: G and the spheres' mean axial velocity over the run.
fn pressure_gradient(dir: &Path) -> Result<(), RunError> {
    let names = ["time", "pressure_gradient", "mean_particle_vy"];
    let Some([times, gs, vs]) = read_columns(&dir.join("timeseries.csv"), names)? else {
        return Ok(());
    };
    let curves = [
        Curve {
            name: "G [Pa/m]",
            times: &times,
            values: &gs,
        },
        Curve {
            name: "spheres' mean v_y [m/s]",
            times: &times,
            values: &vs,
        },
    ];
    // No gas (the spheres alone) or no spheres (the gas alone): that curve is NaN.
    let drawn: Vec<Curve> = (curves.into_iter())
        .filter(|c| c.values.iter().any(|v| v.is_finite()))
        .collect();
    if drawn.is_empty() {
        return Ok(());
    }
    line_plot_png(&dir.join("pressure_gradient.png"), &drawn, 1000, 500)
        .map_err(|e| picture_error(dir, e))?;
    Ok(())
}

/// A horizontal run's slug over time, from `slugs.csv` (absent: nothing drawn):
/// `slug_velocities.png`, the front's speed (central differences of its travel,
/// unwrapped across the seam) and the slug's particles' velocity, as Lethe draws them;
/// `slug_mass_flow.png`, the solids mass flow and the slug's length.
fn slug_pictures(dir: &Path, length: f64) -> Result<(), RunError> {
    let names = [
        "time",
        "front",
        "slug_particle_velocity",
        "solids_mass_flow",
        "slug_length",
    ];
    let Some([times, fronts, particles, flows, lengths]) =
        read_columns(&dir.join("slugs.csv"), names)?
    else {
        return Ok(());
    };
    let mut unwrapped = fronts.clone();
    for k in 1..unwrapped.len() {
        let mut step = fronts[k] - fronts[k - 1];
        step -= length * (step / length).round();
        unwrapped[k] = unwrapped[k - 1] + step;
    }
    let speed: Vec<f64> = (0..times.len())
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(times.len() - 1));
            (unwrapped[b] - unwrapped[a]) / (times[b] - times[a])
        })
        .collect();
    let pictures = [
        (
            "slug_velocities.png",
            "slug front's speed [m/s]",
            &speed,
            "slug's particles' velocity [m/s]",
            &particles,
        ),
        (
            "slug_mass_flow.png",
            "solids mass flow [kg/s]",
            &flows,
            "slug length [m]",
            &lengths,
        ),
    ];
    for (file, first, a, second, b) in pictures {
        if !(a.iter().any(|v| v.is_finite()) && b.iter().any(|v| v.is_finite())) {
            continue; // no slug was found: nothing to draw
        }
        let curves = [
            Curve {
                name: first,
                times: &times,
                values: a,
            },
            Curve {
                name: second,
                times: &times,
                values: b,
            },
        ];
        line_plot_png(&dir.join(file), &curves, 1000, 500).map_err(|e| picture_error(dir, e))?;
    }
    Ok(())
}

/// The columns `names` of the CSV file at `path`, the rows where all parse (a NaN
/// parses); `None` if the file or a column is missing or fewer than two rows remain.
fn read_columns<const N: usize>(
    path: &Path,
    names: [&str; N],
) -> Result<Option<[Vec<f64>; N]>, RunError> {
    if !path.exists() {
        return Ok(None);
    }
    let fail = |e: csv::Error| io_error(path)(std::io::Error::other(e.to_string()));
    let mut reader = csv::Reader::from_path(path).map_err(fail)?;
    let headers = reader.headers().map_err(fail)?.clone();
    let mut columns = [0usize; N];
    for (column, name) in columns.iter_mut().zip(names) {
        let Some(k) = headers.iter().position(|h| h == name) else {
            return Ok(None);
        };
        *column = k;
    }
    let mut values: [Vec<f64>; N] = std::array::from_fn(|_| Vec::new());
    for record in reader.records() {
        let record = record.map_err(fail)?;
        let row: Option<Vec<f64>> = (columns.iter())
            .map(|&k| record.get(k).and_then(|s| s.parse::<f64>().ok()))
            .collect();
        if let Some(row) = row {
            for (column, v) in values.iter_mut().zip(row) {
                column.push(v);
            }
        }
    }
    Ok((values[0].len() >= 2).then_some(values))
}

fn picture_error(dir: &Path, e: impl std::fmt::Display) -> RunError {
    RunError::Io {
        path: dir.to_path_buf(),
        source: std::io::Error::other(e.to_string()),
    }
}
