//! Cell voidage in 3-D: each sphere's volume split exactly over the cells of a
//! [`Grid3`] it overlaps (docs/model.md §10.2).
//!
//! `eps = 1 - V_solid / V_open`, with `V_open` the cell's open volume (its cut
//! fraction of `dx dz dy` in a round pipe), floored at the minimum voidage `eps_m`; no
//! 2-D to 3-D map. Blocked cells ([`Grid3::is_blocked`]) get `eps = 1`.
//!
//! Walls: spheres touch but never cross the walls. Should round-off put a centre
//! closer than `r` to a wall of the square duct, or farther than `W/2 - r` from the
//! round pipe's axis, it is moved back onto that limit for the split, so the sphere lies
//! wholly inside the pipe. Then `sphere ∩ cell ∩ pipe = sphere ∩ cell`: the split
//! needs the cells' rectangles only, never the cylinder. The axis is periodic: a sphere
//! across `y = 0 = H` gives volume to the top and the bottom rows.
//!
//! ## The closed form
//!
//! For the unit ball and distances `a, b, c >= 0`, let `z_pq = sqrt(1 - p^2 - q^2)` and
//! for each pair of planes with `p^2 + q^2 < 1`
//!
//! ```text
//! W(p, q) = atan2(z_pq, p q) + p q z_pq - p (3 - p^2) atan2(z_pq, q) / 2
//!                                       - q (3 - q^2) atan2(z_pq, p) / 2.
//! ```
//!
//! Then the parts of the ball beyond one, two and three planes are
//!
//! ```text
//! K(a)       = vol{x > a}               = pi (1 - a)^2 (2 + a) / 3         (a cap)
//! E(a, b)    = vol{x > a, y > b}        = 2 W(a, b) / 3
//! C(a, b, c) = vol{x > a, y > b, z > c} = [W(a,b) + W(a,c) + W(b,c) - pi - 3 a b c
//!                                          + (pi/4) sum_p p (3 - p^2)] / 3,
//! ```
//!
//! each zero once its corner or edge lies outside the ball (`a^2 + b^2 + c^2 >= 1`,
//! `a^2 + b^2 >= 1`, `a >= 1`); a sphere of radius `r` scales them by `r^3`.
//!
//! Derivation (plugflow's own). The divergence theorem with the field `x / 3` gives,
//! for `R = ball ∩ {x > a, y > b, z > c}`, `V = (S - a A_a - b A_b - c A_c) / 3`: `S`
//! the area of the spherical part (where `x . n = 1`), `A_a` the flat face on `x = a`
//! (where `x . n = -a`), a corner of the disk of radius `sqrt(1 - a^2)`, whose area is
//! elementary. By Archimedes' hat-box theorem the sphere's area element is `dphi dz`,
//! so `S = int_c^{z_ab} (pi/2 - asin(a/rho) - asin(b/rho)) dz`, `rho = sqrt(1 - z^2)`,
//! and the primitive `int asin(a/rho) dz = z asin(a/rho) + a asin(z/sqrt(1 - a^2)) -
//! atan(a z/sqrt(1 - a^2 - z^2))` (differentiate to check). Collecting the terms
//! with `atan(a z_ab/b) + atan(b z_ab/a) = atan2(z_ab, a b)` gives `C`; `E(a, b) =
//! 2 C(a, b, 0)` and `K(a) = 2 E(a, 0)` follow, and reproduce the cap.
//!
//! A box is inclusion-exclusion along each axis,
//! `1[l < x < h] = 1 - 1[x < l] - 1[x > h]`, each half-line written as "beyond a distance `>= 0`" on one side of the
//! centre (with `1[x < l] = 1 - 1[x > l]` for `l > 0`); by the ball's symmetry the side
//! does not matter ([`sphere_box_volume`]). For the split of a sphere no larger than a
//! cell, at most one face plane per axis cuts it, and the eight cells' volumes follow
//! from `K`, `E`, `C` directly ([`split_sphere_volume`]).

use std::f64::consts::PI;

use super::{floor_index, index_to_f64, periodic_index, CouplingError};
use crate::grid3d::Grid3;
use crate::pipe3d::geometry::keep_inside;

/// `4 pi / 3`, the volume of the unit ball.
const UNIT_BALL: f64 = 4.0 / 3.0 * PI;

/// Volume of the unit ball beyond a plane at distance `a >= 0` from its centre
/// (`K(a)`, a spherical cap of height `1 - a`): `pi (1 - a)^2 (2 + a) / 3`, 0 for
/// `a >= 1`.
#[inline]
fn cap(a: f64) -> f64 {
    if a >= 1.0 {
        0.0
    } else {
        PI / 3.0 * (1.0 - a) * (1.0 - a) * (2.0 + a)
    }
}

/// `W(p, q)` of the module doc for `p, q >= 0` with `p^2 + q^2 < 1`, `None` otherwise
/// (the edge of the two planes misses the ball). One square root, three `atan2`.
#[inline]
fn edge_term(p: f64, q: f64) -> Option<f64> {
    let s = (1.0 - p) * (1.0 + p) - q * q;
    if s.is_nan() || s <= 0.0 {
        return None;
    }
    let z = s.sqrt();
    Some(
        z.atan2(p * q) + p * q * z
            - 0.5 * p * (3.0 - p * p) * z.atan2(q)
            - 0.5 * q * (3.0 - q * q) * z.atan2(p),
    )
}

/// `C(a, b, c)` from the three edge terms (the corner inside the ball).
#[inline]
fn corner_from_edges(a: f64, b: f64, c: f64, edges: f64) -> f64 {
    let faces = a * (3.0 - a * a) + b * (3.0 - b * b) + c * (3.0 - c * c);
    (edges - PI - 3.0 * a * b * c + 0.25 * PI * faces) / 3.0
}

/// Volume of the unit ball beyond the planes at the given distances (`None`: no plane
/// on that axis): `4 pi/3`, `K`, `E` or `C` of the module doc.
fn unit_ball_beyond(distances: [Option<f64>; 3]) -> f64 {
    let mut d = [0.0; 3];
    let mut n = 0;
    for distance in distances.into_iter().flatten() {
        if distance >= 1.0 {
            return 0.0;
        }
        d[n] = distance;
        n += 1;
    }
    match n {
        0 => UNIT_BALL,
        1 => cap(d[0]),
        2 => edge_term(d[0], d[1]).map_or(0.0, |w| 2.0 / 3.0 * w),
        _ => {
            let [a, b, c] = d;
            if (1.0 - a) * (1.0 + a) - b * b - c * c <= 0.0 {
                return 0.0;
            }
            // All three edges are inside when the corner is.
            let w = |p, q| edge_term(p, q).unwrap_or(0.0);
            corner_from_edges(a, b, c, w(a, b) + w(a, c) + w(b, c))
        }
    }
}

/// Exact volume of the sphere (centre `[x, y, z]`, radius `r`) inside the box
/// `lo <= x <= hi` (per component; infinite bounds allowed), by inclusion-exclusion
/// along each axis of the closed forms of the module doc (at most 27 terms).
///
/// ```
/// use plugflow::coupling::voidage3d::sphere_box_volume;
/// let v = 4.0 / 3.0 * std::f64::consts::PI;
/// let inf = f64::INFINITY;
/// // A unit sphere centred on an edge of a box holds a quarter of its volume ...
/// let edge = sphere_box_volume([0.0; 3], 1.0, [0.0, 0.0, -2.0], [2.0, 2.0, 2.0]);
/// assert!((edge - v / 4.0).abs() < 1e-15);
/// // ... and a cap of height h = 1/2 is pi h^2 (3 r - h) / 3 = 5 pi / 24.
/// let cap = sphere_box_volume([0.0; 3], 1.0, [-inf, 0.5, -inf], [inf; 3]);
/// assert!((cap - 5.0 * std::f64::consts::PI / 24.0).abs() < 1e-15);
/// ```
pub fn sphere_box_volume(centre: [f64; 3], radius: f64, lo: [f64; 3], hi: [f64; 3]) -> f64 {
    // Per axis: (coefficient, distance) terms; distance `None` is the whole axis.
    let mut terms = [[(0.0, None); 3]; 3];
    for axis in 0..3 {
        if hi[axis].is_nan() || lo[axis].is_nan() || hi[axis] <= lo[axis] {
            return 0.0;
        }
        let l = (lo[axis] - centre[axis]) / radius;
        let h = (hi[axis] - centre[axis]) / radius;
        let mut whole = 1.0;
        // 1[x < l]: beyond -l on the low side, or 1 - (beyond l on the high side).
        let low = if l <= 0.0 {
            (-1.0, Some(-l))
        } else {
            whole -= 1.0;
            (1.0, Some(l))
        };
        // 1[x > h]: beyond h on the high side, or 1 - (beyond -h on the low side).
        let high = if h >= 0.0 {
            (-1.0, Some(h))
        } else {
            whole -= 1.0;
            (1.0, Some(-h))
        };
        terms[axis] = [(whole, None), low, high];
    }
    let mut sum = 0.0;
    for &(cx, dx) in &terms[0] {
        for &(cy, dy) in &terms[1] {
            for &(cz, dz) in &terms[2] {
                let coefficient = cx * cy * cz;
                if coefficient != 0.0 {
                    sum += coefficient * unit_ball_beyond([dx, dy, dz]);
                }
            }
        }
    }
    sum * radius * radius * radius
}

/// Exact volume of the sphere of radius `r` centred at the origin with `x < a`,
/// `y < b` and `z < c` (the 3-D counterpart of
/// [`disk_area_quadrant`](super::voidage::disk_area_quadrant)).
///
/// ```
/// use plugflow::coupling::voidage3d::sphere_octant_volume;
/// let v = 4.0 / 3.0 * std::f64::consts::PI * 8.0; // r = 2
/// assert!((sphere_octant_volume(2.0, 0.0, 0.0, 0.0) - v / 8.0).abs() < 1e-14);
/// assert!((sphere_octant_volume(2.0, 2.0, 2.0, 0.0) - v / 2.0).abs() < 1e-14);
/// ```
pub fn sphere_octant_volume(radius: f64, a: f64, b: f64, c: f64) -> f64 {
    let inf = f64::INFINITY;
    sphere_box_volume([0.0; 3], radius, [-inf; 3], [a, b, c])
}

/// The (up to) eight cells one sphere gives volume to. Unused slots carry zero volume.
///
/// Slot `s` is the cell on the far side of the x-, z- and y-face planes for the bits
/// 0, 1 and 2 of `s` (slot 0: the cell holding the centre).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SphereShares {
    /// Cell indices ([`Grid3::cell`]).
    pub cells: [usize; 8],
    /// Sphere volume in each cell [m^3].
    pub volumes: [f64; 8],
}

/// One axis of the split: the cell holding the centre, its neighbour across the face
/// plane that cuts the sphere, and that plane's distance from the centre in radii
/// (`None` when no face plane cuts the sphere; then `far == near`).
#[derive(Debug, Clone, Copy)]
struct AxisCut {
    near: usize,
    far: usize,
    distance: Option<f64>,
}

impl AxisCut {
    /// The cut of a wall-bounded axis with `n` cells of size `d`, for a centre `c` with
    /// `r <= c <= n d - r`.
    #[inline]
    fn walled(c: f64, radius: f64, d: f64, n: usize) -> AxisCut {
        // The truncating cast clamped at 0 is `floor(.).max(0)`: no library floor.
        let low = (((c - radius) / d) as isize).clamp(0, n as isize - 1) as usize;
        let face = index_to_f64(low + 1) * d;
        if low + 1 < n && c + radius > face {
            Self::across(low, low + 1, face - c, radius)
        } else {
            AxisCut {
                near: low,
                far: low,
                distance: None,
            }
        }
    }

    /// The cut of the periodic axis (`ny` rows of `dy`), for `0 <= y < H`.
    #[inline]
    fn periodic(y: f64, radius: f64, dy: f64, ny: usize) -> AxisCut {
        let raw = floor_index((y - radius) / dy);
        let face = (raw + 1) as f64 * dy; // isize to f64: one instruction
        let low = periodic_index(raw, ny);
        if y + radius > face {
            Self::across(low, periodic_index(raw + 1, ny), face - y, radius)
        } else {
            AxisCut {
                near: low,
                far: low,
                distance: None,
            }
        }
    }

    /// The face between `low` and `high` at signed offset `t` from the centre.
    #[inline]
    fn across(low: usize, high: usize, t: f64, radius: f64) -> AxisCut {
        if t > 0.0 {
            AxisCut {
                near: low,
                far: high,
                distance: Some(t / radius),
            }
        } else {
            AxisCut {
                near: high,
                far: low,
                distance: Some(-t / radius),
            }
        }
    }
}

/// The sphere's centre moved back inside the pipe if round-off put it too near a wall
/// (see the module doc), and its axial position wrapped into `[0, H)`.
#[inline]
fn confine(grid: &Grid3, [x, y, z]: [f64; 3], radius: f64) -> [f64; 3] {
    let y = grid.wrap_y(y);
    let (x, z) = keep_inside(grid.shape, grid.width, radius, x, z);
    [x, y, z]
}

/// Exact split of one sphere's volume over the cells it overlaps.
///
/// `centre` is `[x, y, z]`. Requires `2 r <= min(dx, dz, dy)` (checked by
/// [`Voidage3dCalculator::new`]), so at most one face plane per axis cuts the sphere
/// and it overlaps at most 2 x 2 x 2 cells. A sphere inside one cell (most of them)
/// costs no square root or `atan2`; one cut plane costs a polynomial (the cap), two
/// one `sqrt` and three `atan2`, three (near a cell corner) three and nine. The eight
/// volumes are formed from the parts beyond the planes by inclusion-exclusion, so
/// they add up to `4 pi r^3 / 3` to round-off.
#[inline]
pub fn split_sphere_volume(grid: &Grid3, centre: [f64; 3], radius: f64) -> SphereShares {
    debug_assert!(
        2.0 * radius <= grid.dx.min(grid.dz).min(grid.dy),
        "a sphere larger than a cell"
    );
    let [x, y, z] = confine(grid, centre, radius);
    let ax = AxisCut::walled(x, radius, grid.dx, grid.nx);
    let az = AxisCut::walled(z, radius, grid.dz, grid.nz);
    let ay = AxisCut::periodic(y, radius, grid.dy, grid.ny);
    let r3 = radius * radius * radius;
    let total = UNIT_BALL * r3;
    if ax.distance.is_none() && az.distance.is_none() && ay.distance.is_none() {
        // Most spheres: the whole volume to one cell, no formula.
        return SphereShares {
            cells: [grid.cell(ax.near, az.near, ay.near); 8],
            volumes: [total, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        };
    }
    let cells = std::array::from_fn(|s| {
        let pick = |cut: AxisCut, bit: usize| if s & bit == 0 { cut.near } else { cut.far };
        grid.cell(pick(ax, 1), pick(az, 2), pick(ay, 4))
    });
    let unit = octant_parts(ax.distance, az.distance, ay.distance);
    let mut volumes = unit.map(|v| v * r3);
    // The cell holding the centre takes the remainder, so the sum is the sphere's.
    volumes[0] = total - volumes[1..].iter().sum::<f64>();
    SphereShares { cells, volumes }
}

/// Volumes of the unit ball in the eight octants of three planes at distances
/// `a, b, c >= 0` (`None`: no plane), slot bits 0, 1, 2 for "beyond `a`, `b`, `c`".
/// Slot 0 is left to the caller (the remainder).
#[inline]
fn octant_parts(a: Option<f64>, b: Option<f64>, c: Option<f64>) -> [f64; 8] {
    let k = |d: Option<f64>| d.map_or(0.0, cap);
    let w = |p: Option<f64>, q: Option<f64>| match (p, q) {
        (Some(p), Some(q)) => edge_term(p, q),
        _ => None,
    };
    let (w_ab, w_ac, w_bc) = (w(a, b), w(a, c), w(b, c));
    let e = |w: Option<f64>| w.map_or(0.0, |w| 2.0 / 3.0 * w);
    let (e_ab, e_ac, e_bc) = (e(w_ab), e(w_ac), e(w_bc));
    let corner = match (a, b, c, w_ab, w_ac, w_bc) {
        (Some(a), Some(b), Some(c), Some(ab), Some(ac), Some(bc))
            if (1.0 - a) * (1.0 + a) - b * b - c * c > 0.0 =>
        {
            corner_from_edges(a, b, c, ab + ac + bc)
        }
        _ => 0.0,
    };
    let (k_a, k_b, k_c) = (k(a), k(b), k(c));
    [
        0.0,
        k_a - e_ab - e_ac + corner,
        k_b - e_ab - e_bc + corner,
        e_ab - corner,
        k_c - e_ac - e_bc + corner,
        e_ac - corner,
        e_bc - corner,
        corner,
    ]
}

/// Cell voidage in 3-D from sphere positions, with its per-cell solid-volume workspace.
#[derive(Debug, Clone)]
pub struct Voidage3dCalculator {
    /// Particle radius r_p \[m\].
    radius: f64,
    /// Minimum voidage eps_m \[-\].
    minimum_voidage: f64,
    /// Solid (sphere) volume in each cell [m^3].
    solid_volume: Vec<f64>,
    /// `1 / V_open` of each cross-section cell, 0 where blocked [1/m^3].
    inverse_open_volume: Vec<f64>,
    /// Each sphere's split of the last update.
    shares: Vec<SphereShares>,
}

impl Voidage3dCalculator {
    /// Checks the particle size and the floor against the grid and sizes the
    /// workspaces: needs `d_p <= min(dx, dz, dy)` and `0 <= eps_m < 1`.
    pub fn new(
        grid: &Grid3,
        particle_diameter: f64,
        minimum_voidage: f64,
    ) -> Result<Self, CouplingError> {
        super::check_diameter(particle_diameter)?;
        if particle_diameter > grid.dx.min(grid.dz).min(grid.dy) {
            return Err(CouplingError::SphereLargerThanCell {
                diameter: particle_diameter,
                dx: grid.dx,
                dz: grid.dz,
                dy: grid.dy,
            });
        }
        super::check_minimum_voidage(minimum_voidage)?;
        let volume = grid.cell_volume();
        let inverse_open_volume = (0..grid.nz)
            .flat_map(|k| (0..grid.nx).map(move |i| (i, k)))
            .map(|(i, k)| {
                if grid.is_blocked(grid.cell(i, k, 0)) {
                    0.0
                } else {
                    1.0 / (grid.open_area_fraction(i, k) * volume)
                }
            })
            .collect();
        Ok(Voidage3dCalculator {
            radius: 0.5 * particle_diameter,
            minimum_voidage,
            solid_volume: vec![0.0; grid.cell_count()],
            inverse_open_volume,
            shares: Vec::new(),
        })
    }

    /// Particle radius r_p \[m\].
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// Minimum voidage eps_m \[-\].
    pub fn minimum_voidage(&self) -> f64 {
        self.minimum_voidage
    }

    /// Solid volume per cell from the last [`update`](Self::update) [m^3] (blocked
    /// cells included: there it is at most their open volume, and the gas does not
    /// see it).
    pub fn solid_volume(&self) -> &[f64] {
        &self.solid_volume
    }

    /// Each sphere's split over its cells from the last [`update`](Self::update), in the
    /// order of the positions it was given.
    pub fn shares(&self) -> &[SphereShares] {
        &self.shares
    }

    /// Recomputes the solid volume and the spheres' shares, and writes every cell's voidage, `eps = max(eps_m,
    /// 1 - V_solid / V_open)`, 1 in blocked cells (`voidage.len() ==
    /// grid.cell_count()`, one `x`, `y`, `z` per particle). No allocation once sized.
    pub fn update(&mut self, grid: &Grid3, x: &[f64], y: &[f64], z: &[f64], voidage: &mut [f64]) {
        assert!(
            x.len() == y.len() && y.len() == z.len(),
            "x, y and z must have one entry per particle"
        );
        assert_eq!(voidage.len(), grid.cell_count(), "one voidage per cell");
        assert_eq!(self.solid_volume.len(), grid.cell_count(), "grid changed");
        self.solid_volume.fill(0.0);
        self.shares.resize(x.len(), SphereShares::default());
        for (((&xk, &yk), &zk), slot) in x.iter().zip(y).zip(z).zip(&mut self.shares) {
            let shares = split_sphere_volume(grid, [xk, yk, zk], self.radius);
            // Slots with no volume add exactly 0: skipped.
            for (&cell, &volume) in shares.cells.iter().zip(&shares.volumes) {
                if volume != 0.0 {
                    self.solid_volume[cell] += volume;
                }
            }
            *slot = shares;
        }
        let section = grid.section_cell_count();
        let floor = self.minimum_voidage;
        for (row_eps, row_solid) in voidage
            .chunks_exact_mut(section)
            .zip(self.solid_volume.chunks_exact(section))
        {
            for ((eps, &solid), &inverse) in row_eps
                .iter_mut()
                .zip(row_solid)
                .zip(&self.inverse_open_volume)
            {
                *eps = if inverse == 0.0 {
                    1.0
                } else {
                    (1.0 - solid * inverse).max(floor)
                };
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_reduce_to_each_other_at_zero_distance() {
        // C(a, b, 0) = E(a, b) / 2, E(a, 0) = K(a) / 2, K(0) = half the ball.
        for (a, b) in [(0.0, 0.0), (0.3, 0.1), (0.6, 0.7), (0.05, 0.9)] {
            let e = unit_ball_beyond([Some(a), Some(b), None]);
            let c = unit_ball_beyond([Some(a), Some(b), Some(0.0)]);
            assert!((c - 0.5 * e).abs() < 1e-15, "{a} {b}");
            let k = unit_ball_beyond([Some(a), None, None]);
            assert!((unit_ball_beyond([Some(a), Some(0.0), None]) - 0.5 * k).abs() < 1e-15);
        }
        assert!((cap(0.0) - 0.5 * UNIT_BALL).abs() < 1e-15);
        assert_eq!(cap(1.0), 0.0);
        assert_eq!(unit_ball_beyond([Some(0.6), Some(0.6), Some(0.6)]), 0.0);
    }

    #[test]
    fn parts_vanish_continuously_at_tangency() {
        // A corner or an edge just inside the ball holds almost nothing.
        let a = 0.5f64;
        let b = (1.0 - a * a).sqrt() * (1.0 - 1e-9);
        assert!(unit_ball_beyond([Some(a), Some(b), None]).abs() < 1e-12);
        let c = (1.0 - 2.0 * a * a).sqrt() * (1.0 - 1e-9);
        assert!(unit_ball_beyond([Some(a), Some(a), Some(c)]).abs() < 1e-12);
    }
}
