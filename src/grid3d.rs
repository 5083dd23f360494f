//! Staggered finite-volume grid of the 3-D pipe: a square duct or a round pipe
//! (docs/model.md §10.1).
//!
//! The cross-section is the square `0 <= x <= W`, `0 <= z <= W`; the pipe axis is
//! `0 <= y < H` (periodic), as in the 2-D slice ([`crate::grid`]); `x` is the direction
//! gravity turns in when the pipe is inclined. It is cut into `nx x nz x ny` cells of
//! `dx x dz x dy`. A [`Shape::Round`] pipe is the circle of diameter `W` centred
//! at `(W/2, W/2)`, represented by cut cells: each cell keeps the fraction of its
//! cross-section inside the circle, each x- and z-face the fraction of its length
//! inside it. The pipe is axially uniform, so these fractions depend on `(i, k)` only.
//!
//! Where each field lives (`i` along x, `k` along z, `j` along y):
//! - cell centres `(i, k, j)`: pressure, voidage; index `(j * nz + k) * nx + i`;
//! - x-faces `(i, k, j)`, `i = 0..=nx`: **x-face `i` is the west face of cell `i`**;
//!   index `(j * nz + k) * (nx + 1) + i`;
//! - z-faces `(i, k, j)`, `k = 0..=nz`: **z-face `k` is the lower-z face of cell `k`**;
//!   index `(j * (nz + 1) + k) * nx + i`;
//! - y-faces `(i, k, j)`, `j = 0..ny`: **y-face `j` is the south (lower) face of cell
//!   `j`**; y-face `0` sits at `y = 0 = H` (periodic); index as the cell's.
//!
//! ```text
//!   cross-section (one row j)            along the axis (one column i, k)
//!   z                                    y
//!   ^      w(i,k+1)                      ^      v(i,k,j+1)
//!   |   +----^----+                      |   +----^----+
//!   |   |         |                      |   |         |
//!   |   > u(i,k)  o p(i,k)  > u(i+1,k)   |   |    o    |  p(i,k,j)
//!   |   |         |                      |   |         |
//!   |   +----^----+                      |   +----^----+
//!   |      w(i,k)                        |      v(i,k,j)
//!   +-------------> x                    +-------------> x
//! ```
//!
//! Cross-section cell `(i, k)` has index `k * nx + i` in the per-section arrays of
//! open fractions; cell `(i, k, j)` is `j * nx * nz` past it.

use std::f64::consts::PI;

use thiserror::Error;

use crate::coupling::voidage::{disk_area_quadrant, half_chord};

/// Shape of the pipe's cross-section, inside the square `[0, W] x [0, W]`: a square
/// duct (every cell and face open) or a round pipe of diameter `W` centred at
/// `(W/2, W/2)`, with cut cells. The particles' pipe uses the same.
pub use crate::pipe3d::Shape;

/// Errors raised when a 3-D grid is set up with values it cannot handle.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Grid3Error {
    /// Too few cells along one axis.
    #[error("the 3-D grid needs {name} >= {minimum}, got {count}")]
    TooFewCells {
        name: &'static str,
        count: usize,
        minimum: usize,
    },
    /// A length that must be positive and finite.
    #[error("{name} = {value} m must be positive and finite")]
    NonPositiveSize { name: &'static str, value: f64 },
    /// A blocked-cell threshold outside `[0, 1)`.
    #[error("blocked fraction {value} is out of range: expected 0 <= fraction < 1")]
    BlockedFraction { value: f64 },
}

/// Geometry, indexing and cut cells of the 3-D staggered grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid3 {
    /// Cells across the pipe along x.
    pub nx: usize,
    /// Cells across the pipe along z.
    pub nz: usize,
    /// Cells along the pipe (y).
    pub ny: usize,
    /// Side of the duct, or diameter of the round pipe, W \[m\].
    pub width: f64,
    /// Periodic pipe length H \[m\].
    pub height: f64,
    /// Cell size along x, dx = W / nx \[m\].
    pub dx: f64,
    /// Cell size along z, dz = W / nz \[m\].
    pub dz: f64,
    /// Cell size along y, dy = H / ny \[m\].
    pub dy: f64,
    /// Shape of the cross-section.
    pub shape: Shape,
    /// Cells whose open area fraction is below this are blocked ([`Grid3::is_blocked`]);
    /// [`Grid3::DEFAULT_BLOCKED_FRACTION`] unless set by
    /// [`Grid3::with_blocked_fraction`] \[-\].
    pub blocked_fraction: f64,
    /// Open area fraction of each cross-section cell `(i, k)`, index `k * nx + i`.
    open_area: Vec<f64>,
    /// Open length fraction of each x-face `(i, k)`, index `k * (nx + 1) + i`.
    x_face_open: Vec<f64>,
    /// Open length fraction of each z-face `(i, k)`, index `k * nx + i`.
    z_face_open: Vec<f64>,
}

impl Grid3 {
    /// Default blocked-cell threshold: a cell with less than a millionth of its
    /// cross-section inside the pipe is blocked (its open volume would make the gas
    /// equations stiff and its voidage meaningless).
    pub const DEFAULT_BLOCKED_FRACTION: f64 = 1e-6;

    /// A grid of `nx x nz x ny` cells over `[0, W]^2 x [0, H)`. Needs `nx, nz >= 1`,
    /// `ny >= 3`, `W, H > 0`.
    pub fn new(
        nx: usize,
        nz: usize,
        ny: usize,
        width: f64,
        height: f64,
        shape: Shape,
    ) -> Result<Self, Grid3Error> {
        for (name, count, minimum) in [("nx", nx, 1), ("nz", nz, 1), ("ny", ny, 3)] {
            if count < minimum {
                return Err(Grid3Error::TooFewCells {
                    name,
                    count,
                    minimum,
                });
            }
        }
        for (name, value) in [("width", width), ("height", height)] {
            if !(value > 0.0 && value.is_finite()) {
                return Err(Grid3Error::NonPositiveSize { name, value });
            }
        }
        let mut grid = Grid3 {
            nx,
            nz,
            ny,
            width,
            height,
            dx: width / nx as f64,
            dz: width / nz as f64,
            dy: height / ny as f64,
            shape,
            blocked_fraction: Self::DEFAULT_BLOCKED_FRACTION,
            open_area: vec![1.0; nx * nz],
            x_face_open: vec![1.0; (nx + 1) * nz],
            z_face_open: vec![1.0; nx * (nz + 1)],
        };
        if shape == Shape::Round {
            grid.cut_round_cells();
        }
        Ok(grid)
    }

    /// The same grid with another blocked-cell threshold (`0 <= fraction < 1`).
    pub fn with_blocked_fraction(mut self, fraction: f64) -> Result<Self, Grid3Error> {
        if !(0.0..1.0).contains(&fraction) {
            return Err(Grid3Error::BlockedFraction { value: fraction });
        }
        self.blocked_fraction = fraction;
        Ok(self)
    }

    /// Open fractions of the round pipe's cut cells and faces, exactly.
    ///
    /// Cell `(i, k)`: the area of the circle (radius `R = W/2`, centre `(R, R)`) in
    /// `[x0, x1] x [z0, z1]` (offsets from the centre), by inclusion-exclusion of the
    /// corner areas `P(a, b)` = area of the circle with `x - R > a`, `z - R > b`
    /// ([`disk_area_quadrant`] reflected): `A = P(x0, z0) - P(x1, z0) - P(x0, z1) +
    /// P(x1, z1)`. Each cell is first reflected to the side of the centre lines it
    /// mostly lies on, so the corner areas of a cell at the wall are small and do not
    /// cancel, and put in one order of its two sides, so the square's eight images of
    /// a cell get the same value to the bit. Cells wholly inside or outside get
    /// exactly 1 or 0.
    /// Face at `x` (or `z`): the chord `|z - R| < s`, `s = sqrt(R^2 - (x - R)^2)`,
    /// overlapped with the face's segment.
    fn cut_round_cells(&mut self) {
        let r = 0.5 * self.width;
        let (nx, nz) = (self.nx, self.nz);
        // Offsets from the centre as (2 i - n) dx / 2: mirror faces get exactly
        // opposite offsets.
        let x_at = |i: usize| (2 * i as isize - nx as isize) as f64 * (0.5 * self.dx);
        let z_at = |k: usize| (2 * k as isize - nz as isize) as f64 * (0.5 * self.dz);
        let cell_area = self.dx * self.dz;
        // P(a, b): the area with x - R > a and z - R > b, by the circle's symmetry.
        let p = |a: f64, b: f64| disk_area_quadrant(r, -a, -b);
        for k in 0..nz {
            for i in 0..nx {
                let (x0, x1, z0, z1) = (x_at(i), x_at(i + 1), z_at(k), z_at(k + 1));
                let (near_x, far_x) = nearest_and_farthest(x0, x1);
                let (near_z, far_z) = nearest_and_farthest(z0, z1);
                self.open_area[k * nx + i] = if far_x * far_x + far_z * far_z <= r * r {
                    1.0
                } else if near_x * near_x + near_z * near_z >= r * r {
                    0.0
                } else {
                    let (mut x0, mut x1) = away_from_centre(x0, x1);
                    let (mut z0, mut z1) = away_from_centre(z0, z1);
                    if (x0, x1) > (z0, z1) {
                        // One order for a cell and its transpose.
                        (x0, x1, z0, z1) = (z0, z1, x0, x1);
                    }
                    let area = p(x0, z0) - p(x1, z0) - p(x0, z1) + p(x1, z1);
                    (area / cell_area).clamp(0.0, 1.0)
                };
            }
        }
        let chord_overlap = |offset: f64, lo: f64, hi: f64| {
            let s = half_chord(r, offset);
            (hi.min(s) - lo.max(-s)).max(0.0) / (hi - lo)
        };
        for k in 0..nz {
            for i in 0..=nx {
                self.x_face_open[k * (nx + 1) + i] = chord_overlap(x_at(i), z_at(k), z_at(k + 1));
            }
        }
        for k in 0..=nz {
            for i in 0..nx {
                self.z_face_open[k * nx + i] = chord_overlap(z_at(k), x_at(i), x_at(i + 1));
            }
        }
    }

    /// Number of cells, `nx * nz * ny`.
    pub fn cell_count(&self) -> usize {
        self.nx * self.nz * self.ny
    }
    /// Number of cells in one cross-section, `nx * nz`.
    pub fn section_cell_count(&self) -> usize {
        self.nx * self.nz
    }
    /// Number of x-faces, `(nx + 1) * nz * ny` (walls included).
    pub fn x_face_count(&self) -> usize {
        (self.nx + 1) * self.nz * self.ny
    }
    /// Number of z-faces, `nx * (nz + 1) * ny` (walls included).
    pub fn z_face_count(&self) -> usize {
        self.nx * (self.nz + 1) * self.ny
    }
    /// Number of y-faces, `nx * nz * ny` (periodic).
    pub fn y_face_count(&self) -> usize {
        self.nx * self.nz * self.ny
    }

    /// Index of cell `(i, k, j)`.
    #[inline]
    pub fn cell(&self, i: usize, k: usize, j: usize) -> usize {
        (j * self.nz + k) * self.nx + i
    }
    /// Index of x-face `(i, k, j)`, the west face of cell `(i, k, j)`.
    #[inline]
    pub fn x_face(&self, i: usize, k: usize, j: usize) -> usize {
        (j * self.nz + k) * (self.nx + 1) + i
    }
    /// Index of z-face `(i, k, j)`, the lower-z face of cell `(i, k, j)`.
    #[inline]
    pub fn z_face(&self, i: usize, k: usize, j: usize) -> usize {
        (j * (self.nz + 1) + k) * self.nx + i
    }
    /// Index of y-face `(i, k, j)`, the south face of cell `(i, k, j)`.
    #[inline]
    pub fn y_face(&self, i: usize, k: usize, j: usize) -> usize {
        self.cell(i, k, j)
    }
    /// Cross-section index `k * nx + i` of cell index `cell`.
    #[inline]
    pub fn section_of(&self, cell: usize) -> usize {
        cell % (self.nx * self.nz)
    }

    /// Row above `j`, periodic.
    #[inline]
    pub fn north(&self, j: usize) -> usize {
        crate::periodic::next(j, self.ny)
    }
    /// Row below `j`, periodic.
    #[inline]
    pub fn south(&self, j: usize) -> usize {
        crate::periodic::previous(j, self.ny)
    }

    /// Centre `[x, y, z]` of cell `(i, k, j)` \[m\].
    pub fn cell_centre(&self, i: usize, k: usize, j: usize) -> [f64; 3] {
        [
            (i as f64 + 0.5) * self.dx,
            (j as f64 + 0.5) * self.dy,
            (k as f64 + 0.5) * self.dz,
        ]
    }
    /// Wraps an axial position into `[0, H)` (no division for those already inside).
    #[inline]
    pub fn wrap_y(&self, y: f64) -> f64 {
        crate::periodic::wrap(y, self.height)
    }

    /// Volume of a whole (uncut) cell, `dx dz dy` [m^3].
    pub fn cell_volume(&self) -> f64 {
        self.dx * self.dz * self.dy
    }

    /// Fraction of cross-section cell `(i, k)` inside the pipe, `A_open / (dx dz)` \[-\]:
    /// 1 in a square duct; in a round pipe the exact circle-rectangle area.
    #[inline]
    pub fn open_area_fraction(&self, i: usize, k: usize) -> f64 {
        self.open_area[k * self.nx + i]
    }
    /// Open area fractions of the cross-section cells, index `k * nx + i`.
    pub fn open_area_fractions(&self) -> &[f64] {
        &self.open_area
    }
    /// Fraction of the length of x-face `(i, k)` (`i = 0..=nx`, any row) inside the
    /// pipe \[-\].
    #[inline]
    pub fn x_face_open_fraction(&self, i: usize, k: usize) -> f64 {
        self.x_face_open[k * (self.nx + 1) + i]
    }
    /// Fraction of the length of z-face `(i, k)` (`k = 0..=nz`, any row) inside the
    /// pipe \[-\].
    #[inline]
    pub fn z_face_open_fraction(&self, i: usize, k: usize) -> f64 {
        self.z_face_open[k * self.nx + i]
    }
    /// Open fraction of y-face `(i, k)` (any row): the cell's open area fraction \[-\].
    #[inline]
    pub fn y_face_open_fraction(&self, i: usize, k: usize) -> f64 {
        self.open_area_fraction(i, k)
    }

    /// Open volume of cell index `cell`, `f_open dx dz dy` [m^3].
    #[inline]
    pub fn open_volume(&self, cell: usize) -> f64 {
        self.open_area[self.section_of(cell)] * self.cell_volume()
    }
    /// Open area of the cross-section, the sum of `f_open dx dz` over `(i, k)`
    /// (`W^2` for the duct, `pi W^2 / 4` for the round pipe to round-off) [m^2].
    pub fn total_open_area(&self) -> f64 {
        self.open_area.iter().sum::<f64>() * self.dx * self.dz
    }
    /// Open volume of the whole pipe, `total_open_area() H` [m^3].
    pub fn total_open_volume(&self) -> f64 {
        self.total_open_area() * self.height
    }
    /// Exact area of the cross-section, `W^2` or `pi W^2 / 4` [m^2].
    pub fn section_area(&self) -> f64 {
        match self.shape {
            Shape::Square => self.width * self.width,
            Shape::Round => 0.25 * PI * self.width * self.width,
        }
    }

    /// Whether cell index `cell` is blocked: its open area fraction is below
    /// [`Grid3::blocked_fraction`] (cells wholly outside the round pipe included). The
    /// gas is not solved there and its voidage is 1.
    #[inline]
    pub fn is_blocked(&self, cell: usize) -> bool {
        self.open_area[self.section_of(cell)] < self.blocked_fraction
    }
}

/// `[lo, hi]` reflected to `[-hi, -lo]` if it lies mostly below 0.
fn away_from_centre(lo: f64, hi: f64) -> (f64, f64) {
    if lo + hi < 0.0 {
        (-hi, -lo)
    } else {
        (lo, hi)
    }
}

/// Distances from 0 to the nearest and the farthest point of `[lo, hi]`.
fn nearest_and_farthest(lo: f64, hi: f64) -> (f64, f64) {
    let near = if lo <= 0.0 && hi >= 0.0 {
        0.0
    } else {
        lo.abs().min(hi.abs())
    };
    (near, lo.abs().max(hi.abs()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round(nx: usize, nz: usize) -> Grid3 {
        Grid3::new(nx, nz, 5, 0.06, 0.9, Shape::Round).unwrap()
    }

    #[test]
    fn indices_follow_the_stated_layout() {
        let g = Grid3::new(4, 3, 5, 0.06, 0.9, Shape::Square).unwrap();
        assert_eq!(g.cell(1, 2, 3), (3 * 3 + 2) * 4 + 1);
        assert_eq!(g.x_face(4, 2, 4), g.x_face_count() - 1);
        assert_eq!(g.z_face(3, 3, 4), g.z_face_count() - 1);
        assert_eq!(g.y_face(3, 2, 4), g.y_face_count() - 1);
        assert_eq!(g.section_of(g.cell(1, 2, 3)), 2 * 4 + 1);
        assert_eq!((g.north(4), g.south(0)), (0, 4));
        assert_eq!(g.wrap_y(-0.1), 0.8);
        assert_eq!(g.cell_centre(0, 0, 0), [0.0075, 0.09, 0.01]);
        assert_eq!(g.open_volume(7), g.cell_volume());
        assert!((g.total_open_area() - 0.0036).abs() < 1e-15);
        assert!((0..g.cell_count()).all(|c| !g.is_blocked(c)));
    }

    #[test]
    fn bad_sizes_name_what_is_wrong() {
        let sq = Shape::Square;
        assert_eq!(
            Grid3::new(0, 1, 3, 1.0, 1.0, sq),
            Err(Grid3Error::TooFewCells {
                name: "nx",
                count: 0,
                minimum: 1
            })
        );
        assert!(matches!(
            Grid3::new(1, 1, 2, 1.0, 1.0, sq),
            Err(Grid3Error::TooFewCells { name: "ny", .. })
        ));
        assert!(matches!(
            Grid3::new(1, 0, 3, 1.0, 1.0, sq),
            Err(Grid3Error::TooFewCells { name: "nz", .. })
        ));
        assert!(matches!(
            Grid3::new(1, 1, 3, 0.0, 1.0, sq),
            Err(Grid3Error::NonPositiveSize { name: "width", .. })
        ));
        assert!(matches!(
            Grid3::new(1, 1, 3, 1.0, f64::NAN, sq),
            Err(Grid3Error::NonPositiveSize { name: "height", .. })
        ));
        let g = Grid3::new(1, 1, 3, 1.0, 1.0, sq).unwrap();
        assert!(g.clone().with_blocked_fraction(1.0).is_err());
        assert_eq!(
            g.with_blocked_fraction(0.01).unwrap().blocked_fraction,
            0.01
        );
    }

    #[test]
    fn round_open_areas_sum_to_the_circle() {
        // The circle's area pi W^2 / 4, whatever the grid, to round-off.
        for (nx, nz) in [(1, 1), (2, 2), (3, 3), (6, 6), (7, 5), (40, 40), (41, 39)] {
            let g = round(nx, nz);
            let exact = 0.25 * PI * g.width * g.width;
            let error = (g.total_open_area() - exact).abs() / exact;
            assert!(error < 1e-12, "{nx} x {nz}: relative error {error:e}");
            assert!((g.total_open_volume() - exact * g.height).abs() < 1e-12 * exact);
        }
        // One cell: the whole circle in the square, pi / 4.
        assert!((round(1, 1).open_area_fraction(0, 0) - 0.25 * PI).abs() < 1e-15);
    }

    #[test]
    fn round_fractions_are_in_range_and_one_or_zero_away_from_the_wall() {
        for (nx, nz) in [(1, 1), (6, 6), (7, 5), (40, 40)] {
            let g = round(nx, nz);
            let r = 0.5 * g.width;
            for k in 0..nz {
                for i in 0..nx {
                    let f = g.open_area_fraction(i, k);
                    assert!((0.0..=1.0).contains(&f));
                    assert_eq!(g.y_face_open_fraction(i, k), f);
                    // Distances from the centre to the cell's nearest and farthest points.
                    let span = |n: usize, d: f64| {
                        let (lo, hi) = (n as f64 * d - r, (n + 1) as f64 * d - r);
                        let near = if lo * hi <= 0.0 {
                            0.0
                        } else {
                            lo.abs().min(hi.abs())
                        };
                        (near, lo.abs().max(hi.abs()))
                    };
                    // (With a margin: on the 40 x 40 grid corners such as (12, 16) dx
                    // from the centre lie on the circle, where rounding decides.)
                    let ((nx0, fx), (nz0, fz)) = (span(i, g.dx), span(k, g.dz));
                    if fx * fx + fz * fz <= r * r * (1.0 - 1e-12) {
                        assert_eq!(f, 1.0, "cell ({i}, {k}) inside");
                    }
                    if nx0 * nx0 + nz0 * nz0 >= r * r * (1.0 + 1e-12) {
                        assert_eq!(f, 0.0, "cell ({i}, {k}) outside");
                        assert!(g.is_blocked(g.cell(i, k, 2)));
                    }
                }
            }
            for k in 0..nz {
                for i in 0..=nx {
                    assert!((0.0..=1.0).contains(&g.x_face_open_fraction(i, k)));
                }
                // The walls x = 0, W touch the circle at one point.
                assert_eq!(g.x_face_open_fraction(0, k), 0.0);
                assert_eq!(g.x_face_open_fraction(nx, k), 0.0);
            }
        }
        // 2 x 2 cells: each a quarter circle; the inner faces cut by the circle at
        // their full length, W / 2.
        let g = round(2, 2);
        for (i, k) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            assert!((g.open_area_fraction(i, k) - 0.25 * PI).abs() < 1e-15);
        }
        assert_eq!(g.x_face_open_fraction(1, 0), 1.0);
        assert_eq!(g.z_face_open_fraction(0, 1), 1.0);
    }

    #[test]
    fn round_fractions_have_the_squares_eight_symmetries() {
        // Reflections in x, in z, in both, and the transpose with each.
        let mut worst = 0.0f64;
        for n in [1, 4, 7, 40, 41] {
            let g = round(n, n);
            let m = n - 1;
            for k in 0..n {
                for i in 0..n {
                    let f = g.open_area_fraction(i, k);
                    for (a, b) in [
                        (m - i, k),
                        (i, m - k),
                        (m - i, m - k),
                        (k, i),
                        (m - k, i),
                        (k, m - i),
                        (m - k, m - i),
                    ] {
                        worst = worst.max((g.open_area_fraction(a, b) - f).abs());
                    }
                }
            }
            for k in 0..n {
                for i in 0..=n {
                    let f = g.x_face_open_fraction(i, k);
                    worst = worst.max((g.x_face_open_fraction(n - i, k) - f).abs());
                    worst = worst.max((g.x_face_open_fraction(i, m - k) - f).abs());
                    // x-face (i, k) is z-face (k, i) transposed.
                    worst = worst.max((g.z_face_open_fraction(k, i) - f).abs());
                }
            }
        }
        assert_eq!(worst, 0.0, "the eight images differ");
    }

    #[test]
    fn round_face_fraction_is_the_chord_in_the_face() {
        // 4 x 4 cells, W = 0.06: the x-face x = 0.015 (offset -0.015 from the centre)
        // has the chord |z - 0.03| < sqrt(0.03^2 - 0.015^2) = 0.025981; the face
        // z in [0.015, 0.03] lies wholly inside, z in [0, 0.015] for 0.015 - 0.004019.
        let g = round(4, 4);
        let s = (0.03f64.powi(2) - 0.015f64.powi(2)).sqrt();
        assert_eq!(g.x_face_open_fraction(1, 1), 1.0);
        let f = (0.015 - (0.03 - s)) / 0.015;
        assert!((g.x_face_open_fraction(1, 0) - f).abs() < 1e-14);
        assert!((g.z_face_open_fraction(0, 1) - f).abs() < 1e-14);
    }
}
