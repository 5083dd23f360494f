//! Plug detection from one snapshot of particle positions.
//!
//! 1. **Solids profile.** The pipe `0 <= y < H` is cut into `n_b = round(H / bin_length)`
//!    periodic bins of height `h = H / n_b`. Each particle's disk area is split exactly
//!    over the bins it overlaps (circular segments, periodic), and the bin's
//!    cross-section solids fraction is the 2-D one, `phi_b = A_solid / (W h)`.
//! 2. **Runs.** Bins with `phi_b >= threshold` form runs (periodic: a run may cross
//!    `y = 0 = H`). Runs separated by a gap shorter than `minimum_gap` are merged, then
//!    runs shorter than `minimum_length` are dropped. Each remaining run is a plug.
//! 3. **Members.** A particle belongs to a plug if its centre lies in the run extended
//!    by one bin at each end (a plug's end bins may be only partly filled and so fall
//!    below the threshold; the margin keeps the membership of a rigidly moving plug
//!    fixed). A particle matches at most one plug, the one with the lowest start.
//! 4. **Plug values.** Length `n_run h`; centre = mean of the members' centres,
//!    unwrapped across the seam from the run's start and wrapped back into `[0, H)`;
//!    mean axial particle velocity of the members; mean `phi_b` over the run.
//!
//! In a 3-D pipe ([`PlugDetector::for_spheres`]) step 1 splits each sphere's volume
//! exactly over the bins (spherical segments, `V(t) = pi (r + t)^2 (2r - t) / 3` below
//! a plane `t` above the centre) and the bin's solids fraction is the 3-D one,
//! `phi_b = V_solid / (A h)` over the pipe's cross-section `A`.
//!
//! If every bin is above the threshold the pipe holds one plug of length `H` with all
//! particles as members and its centre the periodic (circular) mean.

use serde::{Deserialize, Serialize};

use super::statistics::periodic_mean;
use super::{check_range, AnalysisError};
use crate::coupling::voidage::disk_area_below;

/// Volume of a sphere of radius `r` centred at the origin below the plane `y = t`:
/// the spherical segment `pi (r + t)^2 (2r - t) / 3` for `-r <= t <= r` (0 below, the
/// whole `4 pi r^3 / 3` above).
///
/// ```
/// use plugflow::analysis::plugs::sphere_volume_below;
/// let r = 0.0015;
/// let whole = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
/// assert!((sphere_volume_below(r, 0.0) - 0.5 * whole).abs() < 1e-24);
/// assert_eq!(sphere_volume_below(r, -r), 0.0);
/// assert!((sphere_volume_below(r, 2.0 * r) - whole).abs() < 1e-24);
/// ```
pub fn sphere_volume_below(r: f64, t: f64) -> f64 {
    let t = t.clamp(-r, r);
    std::f64::consts::PI * (r + t) * (r + t) * (2.0 * r - t) / 3.0
}

/// Settings of plug detection.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlugSettings {
    /// Bin height wanted along the pipe \[m\] (rounded so bins tile `H`); about one
    /// particle diameter.
    pub bin_length: f64,
    /// 2-D solids fraction at or above which a bin is part of a plug \[-\].
    pub threshold: f64,
    /// Runs separated by a gap shorter than this are one plug \[m\].
    pub minimum_gap: f64,
    /// Runs shorter than this are not plugs \[m\].
    pub minimum_length: f64,
}

impl PlugSettings {
    /// Defaults for particles of diameter `d_p` \[m\]: bins of `d_p`, threshold 0.5,
    /// gaps under `3 d_p` merged, plugs under `5 d_p` dropped.
    pub fn for_particle_diameter(diameter: f64) -> Self {
        PlugSettings {
            bin_length: diameter,
            threshold: 0.5,
            minimum_gap: 3.0 * diameter,
            minimum_length: 5.0 * diameter,
        }
    }

    /// Checks the ranges of every setting.
    pub fn validate(&self) -> Result<(), AnalysisError> {
        let b = self.bin_length;
        check_range("bin_length", b, b > 0.0, "> 0 m")?;
        let t = self.threshold;
        check_range("threshold", t, t > 0.0 && t <= 1.0, "0 < threshold <= 1")?;
        let g = self.minimum_gap;
        check_range("minimum_gap", g, g >= 0.0, ">= 0 m")?;
        let l = self.minimum_length;
        check_range("minimum_length", l, l >= 0.0, ">= 0 m")
    }
}

/// One plug in one snapshot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Plug {
    /// Lower end of the run of dense bins, in `[0, H)` \[m\].
    pub start: f64,
    /// Plug length L_p (run of dense bins) \[m\].
    pub length: f64,
    /// Centre: mean of the members' axial positions, in `[0, H)` \[m\].
    pub centre: f64,
    /// Number of member particles.
    pub particle_count: usize,
    /// Mean axial velocity of the members [m/s] (0 without members).
    pub mean_velocity: f64,
    /// Mean 2-D solids fraction over the run \[-\].
    pub solids_fraction: f64,
}

/// The plugs of one snapshot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlugSnapshot {
    /// Time of the snapshot t \[s\].
    pub time: f64,
    /// Plugs in order of their start.
    pub plugs: Vec<Plug>,
    /// Particles in the snapshot.
    pub particle_count: usize,
    /// Fraction of the particles that belong to no plug \[-\].
    pub between_fraction: f64,
}

/// A run of dense bins: first bin and number of bins (periodic).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Run {
    first: usize,
    bins: usize,
}

/// Plug detector with its profile workspace (sized at setup).
#[derive(Debug, Clone)]
pub struct PlugDetector {
    settings: PlugSettings,
    /// Pipe width W \[m\].
    width: f64,
    /// Periodic pipe length H \[m\].
    height: f64,
    /// Particle radius r_p \[m\].
    radius: f64,
    /// Bin height h \[m\].
    bin_height: f64,
    fraction: Vec<f64>,
    runs: Vec<Run>,
    /// The 3-D pipe's cross-section A [m^2], or `None` for the slice (disk areas).
    section: Option<f64>,
}

impl PlugDetector {
    /// Detector for a pipe of width W and periodic length H \[m\] holding particles of
    /// diameter d_p \[m\].
    pub fn new(
        width: f64,
        height: f64,
        particle_diameter: f64,
        settings: PlugSettings,
    ) -> Result<Self, AnalysisError> {
        settings.validate()?;
        check_range("width", width, width > 0.0, "> 0 m")?;
        check_range("height", height, height > 0.0, "> 0 m")?;
        let d = particle_diameter;
        check_range("particle diameter", d, d > 0.0 && d < height, "0 < d_p < H")?;
        let bins = ((height / settings.bin_length).round() as usize).max(3);
        Ok(PlugDetector {
            settings,
            width,
            height,
            radius: 0.5 * particle_diameter,
            bin_height: height / bins as f64,
            fraction: vec![0.0; bins],
            runs: Vec::with_capacity(bins),
            section: None,
        })
    }

    /// Detector for spheres of diameter d_p \[m\] in a 3-D pipe of cross-section
    /// `section_area` A [m^2] and periodic length H \[m\]: the profile is the 3-D
    /// solids fraction of each bin ([`sphere_volume_below`]).
    pub fn for_spheres(
        section_area: f64,
        height: f64,
        particle_diameter: f64,
        settings: PlugSettings,
    ) -> Result<Self, AnalysisError> {
        check_range("section area", section_area, section_area > 0.0, "> 0 m^2")?;
        let mut detector =
            PlugDetector::new(section_area.sqrt(), height, particle_diameter, settings)?;
        detector.section = Some(section_area);
        Ok(detector)
    }

    /// Pipe width W \[m\].
    pub fn width(&self) -> f64 {
        self.width
    }
    /// Periodic pipe length H \[m\].
    pub fn height(&self) -> f64 {
        self.height
    }
    /// Particle diameter d_p \[m\].
    pub fn diameter(&self) -> f64 {
        2.0 * self.radius
    }

    /// The settings in use.
    pub fn settings(&self) -> PlugSettings {
        self.settings
    }
    /// Bin height h \[m\].
    pub fn bin_height(&self) -> f64 {
        self.bin_height
    }
    /// Number of bins along the pipe.
    pub fn bin_count(&self) -> usize {
        self.fraction.len()
    }
    /// Cross-section 2-D solids fraction per bin from the last call \[-\].
    pub fn profile(&self) -> &[f64] {
        &self.fraction
    }

    /// Recomputes the solids profile from the particles' axial positions `y` \[m\].
    pub fn update_profile(&mut self, y: &[f64]) {
        self.fraction.fill(0.0);
        let bins = self.fraction.len();
        let h = self.bin_height;
        let r = self.radius;
        for &yk in y {
            let yc = yk.rem_euclid(self.height);
            let first = ((yc - r) / h).floor() as isize;
            let last = ((yc + r) / h).floor() as isize;
            for b in first..=last {
                let (below, above) = (b as f64 * h - yc, (b + 1) as f64 * h - yc);
                let share = match self.section {
                    None => disk_area_below(r, above) - disk_area_below(r, below),
                    Some(_) => sphere_volume_below(r, above) - sphere_volume_below(r, below),
                };
                self.fraction[b.rem_euclid(bins as isize) as usize] += share;
            }
        }
        let bin_size = match self.section {
            None => self.width * h,
            Some(area) => area * h,
        };
        for phi in &mut self.fraction {
            *phi /= bin_size;
        }
    }

    /// Detects the plugs of a snapshot at time `time` \[s\] from the particles' axial
    /// positions `y` \[m\] and axial velocities `velocity_y` [m/s].
    pub fn detect(&mut self, time: f64, y: &[f64], velocity_y: &[f64]) -> PlugSnapshot {
        assert_eq!(y.len(), velocity_y.len(), "one velocity per particle");
        self.update_profile(y);
        self.find_runs();
        let plugs = if self.runs.len() == 1 && self.runs[0].bins == self.fraction.len() {
            vec![self.whole_pipe_plug(y, velocity_y)]
        } else {
            self.plugs_from_runs(y, velocity_y)
        };
        let in_plugs: usize = plugs.iter().map(|p| p.particle_count).sum();
        let between_fraction = if y.is_empty() {
            0.0
        } else {
            (y.len() - in_plugs) as f64 / y.len() as f64
        };
        PlugSnapshot {
            time,
            plugs,
            particle_count: y.len(),
            between_fraction,
        }
    }

    /// Fills `self.runs` with the merged and filtered runs of dense bins.
    fn find_runs(&mut self) {
        self.runs.clear();
        let n = self.fraction.len();
        let threshold = self.settings.threshold;
        let dense = |b: usize| self.fraction[b % n] >= threshold;
        let Some(start) = (0..n).find(|&b| !dense(b)) else {
            self.runs.push(Run { first: 0, bins: n });
            return;
        };
        // Scan one period from a dilute bin, so no run is cut by the scan's end.
        let mut b = start;
        while b < start + n {
            if dense(b) {
                let first = b;
                while b < start + n && dense(b) {
                    b += 1;
                }
                self.runs.push(Run {
                    first: first % n,
                    bins: b - first,
                });
            } else {
                b += 1;
            }
        }
        self.merge_close_runs();
        let min_bins = self.bins_for(self.settings.minimum_length);
        self.runs.retain(|r| r.bins >= min_bins);
        self.runs.sort_by_key(|r| r.first);
    }

    /// Number of bins a length needs, rounding up (lengths within 1e-9 of a whole number
    /// of bins count as that number).
    fn bins_for(&self, length: f64) -> usize {
        (length / self.bin_height - 1e-9).ceil().max(0.0) as usize
    }

    /// Merges neighbouring runs (in periodic order) whose gap is below `minimum_gap`.
    fn merge_close_runs(&mut self) {
        let n = self.fraction.len();
        let min_gap = self.bins_for(self.settings.minimum_gap);
        let gap = |a: Run, b: Run| (b.first + n - (a.first + a.bins) % n) % n;
        let mut merged = 0;
        for k in 1..self.runs.len() {
            let next = self.runs[k];
            if gap(self.runs[merged], next) < min_gap {
                self.runs[merged].bins = (next.first + next.bins + n - self.runs[merged].first) % n;
            } else {
                merged += 1;
                self.runs[merged] = next;
            }
        }
        self.runs.truncate(merged + 1);
        let count = self.runs.len();
        if count > 1 && gap(self.runs[count - 1], self.runs[0]) < min_gap {
            let (last, first) = (self.runs[count - 1], self.runs[0]);
            self.runs[0] = Run {
                first: last.first,
                bins: (first.first + first.bins + n - last.first) % n,
            };
            self.runs.pop();
        }
    }

    /// Plugs from the runs: members, centre, velocity.
    fn plugs_from_runs(&mut self, y: &[f64], velocity_y: &[f64]) -> Vec<Plug> {
        let h = self.bin_height;
        let height = self.height;
        let mut plugs: Vec<Plug> = Vec::with_capacity(self.runs.len());
        let mut sums = vec![(0.0, 0.0, 0usize); self.runs.len()];
        for (&yk, &vk) in y.iter().zip(velocity_y) {
            for (run, sum) in self.runs.iter().zip(sums.iter_mut()) {
                let lower = run.first as f64 * h - h;
                let offset = (yk - lower).rem_euclid(height);
                if offset < (run.bins + 2) as f64 * h {
                    sum.0 += lower + offset;
                    sum.1 += vk;
                    sum.2 += 1;
                    break;
                }
            }
        }
        for (run, &(y_sum, v_sum, count)) in self.runs.iter().zip(&sums) {
            let start = run.first as f64 * h;
            let length = run.bins as f64 * h;
            let centre = if count > 0 {
                y_sum / count as f64
            } else {
                start + 0.5 * length
            };
            plugs.push(Plug {
                start,
                length,
                centre: centre.rem_euclid(height),
                particle_count: count,
                mean_velocity: if count > 0 { v_sum / count as f64 } else { 0.0 },
                solids_fraction: self.run_mean_fraction(*run),
            });
        }
        plugs
    }

    /// The pipe full of dense bins: one plug of length H.
    fn whole_pipe_plug(&self, y: &[f64], velocity_y: &[f64]) -> Plug {
        let count = y.len();
        Plug {
            start: 0.0,
            length: self.height,
            centre: periodic_mean(y, self.height).unwrap_or(0.5 * self.height),
            particle_count: count,
            mean_velocity: velocity_y.iter().sum::<f64>() / count.max(1) as f64,
            solids_fraction: self.run_mean_fraction(Run {
                first: 0,
                bins: self.fraction.len(),
            }),
        }
    }

    fn run_mean_fraction(&self, run: Run) -> f64 {
        let n = self.fraction.len();
        let sum: f64 = (run.first..run.first + run.bins)
            .map(|b| self.fraction[b % n])
            .sum();
        sum / run.bins as f64
    }
}
