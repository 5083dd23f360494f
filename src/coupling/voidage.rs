//! Cell voidage from the particle positions (docs/model.md §4.1).
//!
//! Two steps:
//! 1. the solid area each cell holds: every particle's disk area is split over the
//!    cells it overlaps ([`VoidageScheme::AreaSplit`], exact disk-rectangle
//!    intersection) or counted whole in the cell of its centre
//!    ([`VoidageScheme::CentreCount`]); the 2-D voidage is
//!    `eps_2d = 1 - A_solid / (dx dy)`;
//! 2. the 2-D value is mapped to a 3-D one ([`VoidageMap`]) and floored at the minimum
//!    voidage `eps_m`.
//!
//! Walls: particles touch but never cross `x = 0, W`; should round-off put a centre
//! closer than `r_p` to a wall, the disk is moved back onto the wall for the split, so
//! no area is ever lost. The pipe is periodic in `y`: a disk across `y = 0 = H` gives
//! area to the top and the bottom rows.

use std::f64::consts::PI;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::{floor_index, index_to_f64, periodic_index, wrap_axial, CouplingError};
use crate::grid::Grid;

/// How a particle's area is given to cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum VoidageScheme {
    /// Exact area of the disk inside each cell it overlaps (default; smooth in time).
    #[default]
    AreaSplit,
    /// The whole disk area to the cell holding the centre (`eps_2d = 1 - N* pi r^2 /
    /// (dx dy)`, docs/model.md §4.1); jumps when a centre crosses a face.
    CentreCount,
}

impl VoidageScheme {
    const VALID: &'static str = "area-split, centre-count";

    /// Name used in case files.
    pub fn name(self) -> &'static str {
        match self {
            VoidageScheme::AreaSplit => "area-split",
            VoidageScheme::CentreCount => "centre-count",
        }
    }
}

impl FromStr for VoidageScheme {
    type Err = CouplingError;
    fn from_str(name: &str) -> Result<Self, Self::Err> {
        match name {
            "area-split" => Ok(VoidageScheme::AreaSplit),
            "centre-count" => Ok(VoidageScheme::CentreCount),
            _ => Err(CouplingError::UnknownModel {
                family: "voidage scheme",
                found: name.to_string(),
                valid: Self::VALID,
            }),
        }
    }
}

/// Map from the 2-D (disk area) voidage to the 3-D one the gas and drag law see.
///
/// `eps_3d = 1 - k (1 - eps_2d)^(3/2)` (Ouyang & Li 1999; Hoomans et al. 1996), or the
/// volume-consistent slab map. Valid for `0 <= eps_2d <= 1`.
///
/// ```
/// use plugflow::coupling::voidage::VoidageMap;
/// // Hexagonal disk packing (eps_2d = 1 - pi/(2 sqrt 3)) maps to FCC (1 - pi/(3 sqrt 2)).
/// let hex = 1.0 - std::f64::consts::PI / (2.0 * 3f64.sqrt());
/// let fcc = 1.0 - std::f64::consts::PI / (3.0 * 2f64.sqrt());
/// assert!((VoidageMap::Hoomans.to_3d(hex) - fcc).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum VoidageMap {
    /// `k = 2 / sqrt(pi sqrt 3) = 0.8574` (Hoomans et al. 1996): maps hexagonal disk
    /// packing (0.0931) onto FCC sphere packing (0.2595). Default (docs/model.md §4.1).
    #[default]
    Hoomans,
    /// `k = sqrt 2 / sqrt(pi sqrt 3) = 0.6063`, the paper's printed coefficient (almost
    /// certainly a misprint; its densest reachable voidage is 0.476).
    AsPrinted,
    /// `eps_3d = 1 - (2/3)(1 - eps_2d)`: the solid volume of spheres of one diameter
    /// in a slab one diameter thick (`V_p = (2/3) A_p d_p`); the only map for which
    /// `(1 - eps) V_cell` equals the particle volume in the cell (docs/model.md §4.1).
    Slab,
}

impl VoidageMap {
    const VALID: &'static str = "hoomans, as-printed, slab";

    /// Coefficient `k` of `1 - k (1 - eps_2d)^(3/2)`; `None` for the slab map.
    pub fn coefficient(self) -> Option<f64> {
        let hex = (PI * 3f64.sqrt()).sqrt();
        match self {
            VoidageMap::Hoomans => Some(2.0 / hex),
            VoidageMap::AsPrinted => Some(2f64.sqrt() / hex),
            VoidageMap::Slab => None,
        }
    }

    /// 3-D voidage from the 2-D one, without the floor.
    #[inline]
    pub fn to_3d(self, voidage_2d: f64) -> f64 {
        let solid_2d = (1.0 - voidage_2d).max(0.0);
        match self.coefficient() {
            Some(k) => 1.0 - k * solid_2d * solid_2d.sqrt(),
            None => 1.0 - 2.0 / 3.0 * solid_2d,
        }
    }

    /// Name used in case files.
    pub fn name(self) -> &'static str {
        match self {
            VoidageMap::Hoomans => "hoomans",
            VoidageMap::AsPrinted => "as-printed",
            VoidageMap::Slab => "slab",
        }
    }
}

impl FromStr for VoidageMap {
    type Err = CouplingError;
    fn from_str(name: &str) -> Result<Self, Self::Err> {
        match name {
            "hoomans" => Ok(VoidageMap::Hoomans),
            "as-printed" => Ok(VoidageMap::AsPrinted),
            "slab" => Ok(VoidageMap::Slab),
            _ => Err(CouplingError::UnknownModel {
                family: "voidage map",
                found: name.to_string(),
                valid: Self::VALID,
            }),
        }
    }
}

/// Settings of the voidage calculation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VoidageSettings {
    /// How particle area is given to cells.
    pub scheme: VoidageScheme,
    /// 2-D to 3-D map.
    pub map: VoidageMap,
    /// Minimum voidage eps_m \[-\] (floor of the mapped value; the paper's 0.4).
    pub minimum_voidage: f64,
}

impl Default for VoidageSettings {
    fn default() -> Self {
        VoidageSettings {
            scheme: VoidageScheme::AreaSplit,
            map: VoidageMap::Hoomans,
            minimum_voidage: 0.4,
        }
    }
}

/// The (up to) four cells one disk gives area to. Unused slots carry zero area.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CellShares {
    /// Cell indices (`Grid::cell`).
    pub cells: [usize; 4],
    /// Disk area in each cell [m^2].
    pub areas: [f64; 4],
}

/// Area of the disk of radius `r` centred at the origin with `y < b` (a circular
/// segment): `b sqrt(r^2 - b^2) + r^2 asin(b / r) + pi r^2 / 2`.
pub fn disk_area_below(radius: f64, b: f64) -> f64 {
    let t = b.clamp(-radius, radius);
    segment_from_chord(radius, chord_primitive(radius, t))
}

/// [`disk_area_below`] from `S(t)`, `t = clamp(b, -r, r)`: `2 S(t) + pi r^2 / 2`.
#[inline]
fn segment_from_chord(radius: f64, chord_t: f64) -> f64 {
    2.0 * chord_t + 0.5 * PI * radius * radius
}

/// Area of the disk of radius `r` centred at the origin with `x < a` and `y < b`.
///
/// `A = integral over x in (-r, a) of [clamp(b, -s, s) + s] dx`, `s = sqrt(r^2 - x^2)`,
/// evaluated in closed form with a continuous primitive of `clamp(b, -s, s)`.
pub fn disk_area_quadrant(radius: f64, a: f64, b: f64) -> f64 {
    let t = a.clamp(-radius, radius);
    quadrant_from_chord(radius, t, b, chord_primitive(radius, t))
}

/// [`disk_area_quadrant`] at `t = clamp(a, -r, r)` given `S(t)` (shared with the
/// segment left of `a` in [`split_disk_area`], so a corner costs one `atan2` less).
/// `S(-r) = -pi r^2 / 4` needs none.
fn quadrant_from_chord(radius: f64, t: f64, b: f64, chord_t: f64) -> f64 {
    let clamped = clamp_primitive(radius, b, t, chord_t) - clamp_primitive_at_start(radius, b);
    let lower_half = chord_t - chord_primitive_at_start(radius);
    clamped + lower_half
}

/// `S(x) = (x sqrt(r^2 - x^2) + r^2 asin(x / r)) / 2`, the primitive of `sqrt(r^2 - x^2)`.
///
/// Evaluated as `sqrt((r - x)(r + x))` and `atan2(x, s)`: near `|x| = r` the textbook
/// `sqrt(r^2 - x^2)` and `asin(x / r)` turn a rounding of `x` into an error of order
/// `r^2 sqrt(machine epsilon)` (1e-8 of the disk area) in a barely cut segment.
#[inline]
fn chord_primitive(radius: f64, x: f64) -> f64 {
    let s = half_chord(radius, x);
    0.5 * (x * s + radius * radius * x.atan2(s))
}

/// `S(-r) = r^2 atan2(-r, 0) / 2 = -pi r^2 / 4`, written as [`chord_primitive`] would
/// round it (`atan2(-r, 0)` is exactly `-pi/2` in floating point).
#[inline]
fn chord_primitive_at_start(radius: f64) -> f64 {
    0.5 * (radius * radius * -std::f64::consts::FRAC_PI_2)
}

/// `sqrt(r^2 - x^2)` as `sqrt((r - x)(r + x))`, 0 outside `[-r, r]`.
#[inline]
pub(crate) fn half_chord(radius: f64, x: f64) -> f64 {
    ((radius - x) * (radius + x)).max(0.0).sqrt()
}

/// A continuous primitive of `clamp(c, -s(x), s(x))` on `[-r, r]`, at `x` with
/// `chord_x = S(x)`: equal to `c` where `|x| < x_c = sqrt(r^2 - c^2)`, to `sign(c) s(x)`
/// outside. `S` is odd, so `S(-x_c) = -S(x_c)` costs one `atan2`.
fn clamp_primitive(radius: f64, c: f64, x: f64, chord_x: f64) -> f64 {
    let sign = if c < 0.0 { -1.0 } else { 1.0 };
    if c.abs() >= radius {
        return sign * chord_x;
    }
    let xc = half_chord(radius, c);
    if x <= -xc {
        return sign * chord_x;
    }
    let chord_xc = chord_primitive(radius, xc);
    let base = -sign * chord_xc;
    if x < xc {
        base + c * (x + xc)
    } else {
        base + 2.0 * c * xc + sign * (chord_x - chord_xc)
    }
}

/// [`clamp_primitive`] at `x = -r`: always on the `sign(c) s(x)` branch, `sign(c) S(-r)`.
#[inline]
fn clamp_primitive_at_start(radius: f64, c: f64) -> f64 {
    let sign = if c < 0.0 { -1.0 } else { 1.0 };
    sign * chord_primitive_at_start(radius)
}

/// Exact split of one disk's area over the cells it overlaps.
///
/// Requires `2 r <= dx` and `2 r <= dy` (checked by [`VoidageCalculator::new`]), so a
/// disk overlaps at most two columns and two rows. The four shares are computed from
/// the areas left of the x-face, below the y-face and in the lower-left quadrant, so
/// they add up to `pi r^2` to round-off.
#[inline]
pub fn split_disk_area(grid: &Grid, radius: f64, x: f64, y: f64) -> CellShares {
    let xc = x.clamp(radius, (grid.width - radius).max(radius));
    let yc = wrap_axial(grid, y);
    let total = PI * radius * radius;

    // The truncating cast clamped at 0 is `floor(.).max(0)`: no library floor.
    let i_low = (((xc - radius) / grid.dx) as isize).clamp(0, grid.nx as isize - 1) as usize;
    let x_face = index_to_f64(i_low + 1) * grid.dx;
    let x_split = i_low + 1 < grid.nx && xc + radius > x_face;

    let j_raw = floor_index((yc - radius) / grid.dy);
    let y_face = (j_raw + 1) as f64 * grid.dy; // isize to f64: one instruction
    let y_split = yc + radius > y_face;
    let j_low = periodic_index(j_raw, grid.ny);

    if !(x_split || y_split) {
        // Most disks (cells are 3.3 x 6.7 diameters): the whole area to one cell.
        let cell = grid.cell(i_low, j_low);
        return CellShares {
            cells: [cell; 4],
            areas: [total, 0.0, 0.0, 0.0],
        };
    }
    let i_high = if x_split { i_low + 1 } else { i_low };
    let j_high = if y_split {
        periodic_index(j_raw + 1, grid.ny)
    } else {
        j_low
    };

    // S(t) at the clamped face offsets, shared by the segments and the quadrant.
    let tx = (x_face - xc).clamp(-radius, radius);
    let chord_x = if x_split {
        chord_primitive(radius, tx)
    } else {
        0.0
    };
    let left = if x_split {
        segment_from_chord(radius, chord_x)
    } else {
        total
    };
    let bottom = if y_split {
        disk_area_below(radius, y_face - yc)
    } else {
        total
    };
    let lower_left = match (x_split, y_split) {
        (true, true) => quadrant_from_chord(radius, tx, y_face - yc, chord_x),
        (true, false) => left,
        (false, true) => bottom,
        (false, false) => total,
    };
    CellShares {
        cells: [
            grid.cell(i_low, j_low),
            grid.cell(i_high, j_low),
            grid.cell(i_low, j_high),
            grid.cell(i_high, j_high),
        ],
        areas: [
            lower_left,
            bottom - lower_left,
            left - lower_left,
            total - left - bottom + lower_left,
        ],
    }
}

/// The whole disk area to the cell holding the centre.
pub fn count_disk_by_centre(grid: &Grid, radius: f64, x: f64, y: f64) -> CellShares {
    // Saturating casts of non-negative values: `floor(.).max(0)`.
    let i = ((x / grid.dx) as usize).min(grid.nx - 1);
    let j = ((wrap_axial(grid, y) / grid.dy) as usize).min(grid.ny - 1);
    let cell = grid.cell(i, j);
    CellShares {
        cells: [cell; 4],
        areas: [PI * radius * radius, 0.0, 0.0, 0.0],
    }
}

/// Cell voidage from particle positions, with its per-cell solid-area workspace.
#[derive(Debug, Clone)]
pub struct VoidageCalculator {
    settings: VoidageSettings,
    /// Particle radius r_p \[m\].
    radius: f64,
    /// Solid (disk) area in each cell [m^2].
    solid_area: Vec<f64>,
}

impl VoidageCalculator {
    /// Checks the settings against the grid and sizes the workspace.
    pub fn new(
        grid: &Grid,
        particle_diameter: f64,
        settings: VoidageSettings,
    ) -> Result<Self, CouplingError> {
        super::check_diameter(particle_diameter)?;
        if particle_diameter > grid.dx || particle_diameter > grid.dy {
            return Err(CouplingError::ParticleLargerThanCell {
                diameter: particle_diameter,
                dx: grid.dx,
                dy: grid.dy,
            });
        }
        super::check_minimum_voidage(settings.minimum_voidage)?;
        Ok(VoidageCalculator {
            settings,
            radius: 0.5 * particle_diameter,
            solid_area: vec![0.0; grid.cell_count()],
        })
    }

    /// The settings in use.
    pub fn settings(&self) -> VoidageSettings {
        self.settings
    }

    /// Solid area per cell from the last [`update`](Self::update) [m^2].
    pub fn solid_area(&self) -> &[f64] {
        &self.solid_area
    }

    /// 2-D voidage of cell `cell` from the last update, `1 - A_solid / (dx dy)`.
    pub fn voidage_2d(&self, grid: &Grid, cell: usize) -> f64 {
        1.0 - self.solid_area[cell] / (grid.dx * grid.dy)
    }

    /// Shares of one particle under the configured scheme.
    #[inline]
    pub fn shares(&self, grid: &Grid, x: f64, y: f64) -> CellShares {
        match self.settings.scheme {
            VoidageScheme::AreaSplit => split_disk_area(grid, self.radius, x, y),
            VoidageScheme::CentreCount => count_disk_by_centre(grid, self.radius, x, y),
        }
    }

    /// Recomputes the solid area and writes the floored 3-D voidage of every cell
    /// (`voidage.len() == grid.cell_count()`). No allocation.
    pub fn update(&mut self, grid: &Grid, x: &[f64], y: &[f64], voidage: &mut [f64]) {
        assert_eq!(x.len(), y.len(), "x and y must have one entry per particle");
        assert_eq!(voidage.len(), grid.cell_count(), "one voidage per cell");
        self.solid_area.fill(0.0);
        for (&xk, &yk) in x.iter().zip(y) {
            let shares = self.shares(grid, xk, yk);
            // Slots with no area add exactly 0: skipped, which leaves one addition for a
            // disk inside one cell once `split_disk_area` is inlined here.
            for (&cell, &area) in shares.cells.iter().zip(&shares.areas) {
                if area != 0.0 {
                    self.solid_area[cell] += area;
                }
            }
        }
        let cell_area = grid.dx * grid.dy;
        let map = self.settings.map;
        let floor = self.settings.minimum_voidage;
        for (eps, &area) in voidage.iter_mut().zip(&self.solid_area) {
            *eps = map.to_3d(1.0 - area / cell_area).max(floor);
        }
    }
}
