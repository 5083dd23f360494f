//! Weights between each particle and the staggered grid.
//!
//! Each particle gets three bilinear (cloud-in-cell) stencils of four nodes each:
//! - x-faces (gas `u`, at `(i dx, (j + 1/2) dy)`),
//! - y-faces (gas `v`, at `((i + 1/2) dx, j dy)`),
//! - cell centres (voidage, pressure, at `((i + 1/2) dx, (j + 1/2) dy)`).
//!
//! Bilinear weights are the area-weighted share of a particle-centred box of one cell
//! size over the face-centred (or cell-centred) control volumes; they reproduce any field
//! linear in `x` and `y` exactly and sum to 1 per particle and per component. The same
//! weights interpolate gas values to a particle and spread its reaction back onto the
//! gas (see [`super::exchange`]), which is what makes the exchange conservative.
//!
//! Periodic in `y`: the nodes below the first row are the top row's.
//!
//! The pressure gradient at a particle is the cell-centred gradient of
//! [`pressure_gradient_at_cells`] interpolated with the cell stencil.
//!
//! Next to the walls (`x < dx/2` or `x > W - dx/2`):
//! - `v` and cell-centred values have no node closer to the wall: the stencil takes the
//!   nearest column only (constant extrapolation across the half cell). So every `v`
//!   weight falls on a solved face and the axial exchange is exactly conservative.
//! - `u` has its wall faces `i = 0, nx` (where `u = 0`, no-slip). With
//!   [`WallTreatment::NoSlip`] (default) the stencil includes them, so the interpolated
//!   `u` falls linearly to 0 at the wall; the share of the reaction that lands on a wall
//!   face is momentum passed to the wall through the no-slip gas film (the gas solver
//!   does not solve those faces; [`super::exchange::MomentumExchange`] reports it).
//!   With [`WallTreatment::Extrapolate`] the wall-face weight moves to the adjacent
//!   interior face, so the gas takes all the reaction (requires `nx >= 2`).

use serde::{Deserialize, Serialize};

use super::{floor_index, index_to_f64, periodic_index, wrap_axial};
use crate::grid::Grid;

/// How the `u` stencil treats the wall faces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WallTreatment {
    /// Wall faces (u = 0) are nodes of the stencil.
    #[default]
    NoSlip,
    /// Wall-face weight moved to the nearest interior face.
    Extrapolate,
}

/// Four nodes and their weights (summing to 1). Repeated indices are allowed.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Stencil {
    /// Node indices (face or cell index of the grid).
    pub index: [usize; 4],
    /// Weights w_kf \[-\].
    pub weight: [f64; 4],
}

impl Stencil {
    /// `sum_f w_f phi_f`.
    #[inline]
    pub fn apply(&self, field: &[f64]) -> f64 {
        self.weight
            .iter()
            .zip(&self.index)
            .map(|(w, &f)| w * field[f])
            .sum()
    }
}

/// Two neighbouring nodes along one axis and the fraction `f` towards the second.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Pair {
    pub(crate) first: usize,
    pub(crate) second: usize,
    pub(crate) fraction: f64,
}

// The pairs take the position in units of the spacing, `scaled = position / h`, which
// the four pairs of a particle share (two divisions instead of four).

/// Nodes at `(n + offset) h`, `n = 0..count`, periodic with period `count h`.
#[inline]
pub(crate) fn periodic_pair(scaled: f64, offset: f64, count: usize) -> Pair {
    let s = scaled - offset;
    let n = floor_index(s);
    let fraction = s - n as f64;
    Pair {
        first: periodic_index(n, count),
        second: periodic_index(n + 1, count),
        fraction,
    }
}

/// Nodes at `(n + 1/2) h`, `n = 0..count`, bounded by walls at `0` and `count h`:
/// constant extrapolation in the half cells next to the walls.
#[inline]
pub(crate) fn centred_bounded_pair(scaled: f64, count: usize) -> Pair {
    let s = scaled - 0.5;
    let last = index_to_f64(count - 1);
    if s <= 0.0 {
        return Pair {
            first: 0,
            second: 0,
            fraction: 0.0,
        };
    }
    if s >= last {
        return Pair {
            first: count - 1,
            second: count - 1,
            fraction: 0.0,
        };
    }
    // 0 < s < count - 1 here, so the truncating cast is the floor (signed: cheaper).
    let n = s as isize;
    Pair {
        first: n as usize,
        second: n as usize + 1,
        fraction: s - n as f64,
    }
}

/// Nodes at `n h`, `n = 0..=count` (the x-faces, walls included).
#[inline]
pub(crate) fn face_bounded_pair(scaled: f64, count: usize, wall: WallTreatment) -> Pair {
    let s = scaled.clamp(0.0, index_to_f64(count));
    // 0 <= s here, so the truncating cast is the floor (signed: cheaper).
    let n = (s as isize).min(count as isize - 1);
    let mut pair = Pair {
        first: n as usize,
        second: n as usize + 1,
        fraction: s - n as f64,
    };
    if wall == WallTreatment::Extrapolate && count >= 2 {
        pair.first = pair.first.max(1);
        pair.second = pair.second.min(count - 1);
    }
    pair
}

/// Bilinear weights of the tensor product of two pairs; `node(i, j)` gives the index.
fn bilinear(px: Pair, py: Pair, node: impl Fn(usize, usize) -> usize) -> Stencil {
    let (fx, fy) = (px.fraction, py.fraction);
    Stencil {
        index: [
            node(px.first, py.first),
            node(px.second, py.first),
            node(px.first, py.second),
            node(px.second, py.second),
        ],
        weight: [
            (1.0 - fx) * (1.0 - fy),
            fx * (1.0 - fy),
            (1.0 - fx) * fy,
            fx * fy,
        ],
    }
}

/// The four axis pairs of a particle, from which its three stencils are built: one
/// wrap of `y`, two divisions and four floors instead of three wraps, six divisions
/// and six floors.
struct AxisPairs {
    /// Along x to the x-faces `i dx`.
    x_face: Pair,
    /// Along x to the column centres `(i + 1/2) dx`.
    x_centre: Pair,
    /// Along y to the row centres `(j + 1/2) dy` (u and cell-centred values).
    y_centre: Pair,
    /// Along y to the y-faces `j dy`.
    y_face: Pair,
}

impl AxisPairs {
    /// Always inlined, so that the grid's constants leave the loop over particles.
    #[inline(always)]
    fn new(grid: &Grid, x: f64, y: f64, wall: WallTreatment) -> Self {
        let (sx, sy) = (x / grid.dx, wrap_axial(grid, y) / grid.dy);
        AxisPairs {
            x_face: face_bounded_pair(sx, grid.nx, wall),
            x_centre: centred_bounded_pair(sx, grid.nx),
            y_centre: periodic_pair(sy, 0.5, grid.ny),
            y_face: periodic_pair(sy, 0.0, grid.ny),
        }
    }
    #[inline]
    fn x_face_stencil(&self, grid: &Grid) -> Stencil {
        bilinear(self.x_face, self.y_centre, |i, j| grid.x_face(i, j))
    }
    #[inline]
    fn y_face_stencil(&self, grid: &Grid) -> Stencil {
        bilinear(self.x_centre, self.y_face, |i, j| grid.y_face(i, j))
    }
    #[inline]
    fn cell_stencil(&self, grid: &Grid) -> Stencil {
        bilinear(self.x_centre, self.y_centre, |i, j| grid.cell(i, j))
    }
}

/// Stencil from a particle at `(x, y)` to the x-faces (gas `u`).
pub fn x_face_stencil(grid: &Grid, x: f64, y: f64, wall: WallTreatment) -> Stencil {
    AxisPairs::new(grid, x, y, wall).x_face_stencil(grid)
}

/// Stencil from a particle at `(x, y)` to the y-faces (gas `v`).
pub fn y_face_stencil(grid: &Grid, x: f64, y: f64) -> Stencil {
    AxisPairs::new(grid, x, y, WallTreatment::NoSlip).y_face_stencil(grid)
}

/// Stencil from a particle at `(x, y)` to the cell centres (voidage, pressure).
pub fn cell_stencil(grid: &Grid, x: f64, y: f64) -> Stencil {
    AxisPairs::new(grid, x, y, WallTreatment::NoSlip).cell_stencil(grid)
}

/// The three stencils of every particle, recomputed each step in place.
#[derive(Debug, Clone, Default)]
pub struct InterpolationWeights {
    wall: WallTreatment,
    x_face: Vec<Stencil>,
    y_face: Vec<Stencil>,
    cell: Vec<Stencil>,
}

impl InterpolationWeights {
    /// Workspace for up to `particle_capacity` particles.
    pub fn new(particle_capacity: usize, wall: WallTreatment) -> Self {
        InterpolationWeights {
            wall,
            x_face: Vec::with_capacity(particle_capacity),
            y_face: Vec::with_capacity(particle_capacity),
            cell: Vec::with_capacity(particle_capacity),
        }
    }

    /// Recomputes the stencils for particles at `(x[k], y[k])` (allocates only if the
    /// particle count exceeds the capacity given at setup).
    pub fn update(&mut self, grid: &Grid, x: &[f64], y: &[f64]) {
        assert_eq!(x.len(), y.len(), "x and y must have one entry per particle");
        let n = x.len();
        self.x_face.resize(n, Stencil::default());
        self.y_face.resize(n, Stencil::default());
        self.cell.resize(n, Stencil::default());
        let stencils = self
            .x_face
            .iter_mut()
            .zip(&mut self.y_face)
            .zip(&mut self.cell);
        for (((x_face, y_face), cell), (&xk, &yk)) in stencils.zip(x.iter().zip(y)) {
            let pairs = AxisPairs::new(grid, xk, yk, self.wall);
            *x_face = pairs.x_face_stencil(grid);
            *y_face = pairs.y_face_stencil(grid);
            *cell = pairs.cell_stencil(grid);
        }
    }

    /// Number of particles of the last update.
    pub fn len(&self) -> usize {
        self.x_face.len()
    }
    /// True before the first update or with no particles.
    pub fn is_empty(&self) -> bool {
        self.x_face.is_empty()
    }
    /// The wall treatment of the `u` stencils.
    pub fn wall_treatment(&self) -> WallTreatment {
        self.wall
    }
    /// Stencils to the x-faces, one per particle.
    pub fn x_face(&self) -> &[Stencil] {
        &self.x_face
    }
    /// Stencils to the y-faces, one per particle.
    pub fn y_face(&self) -> &[Stencil] {
        &self.y_face
    }
    /// Stencils to the cell centres, one per particle.
    pub fn cell(&self) -> &[Stencil] {
        &self.cell
    }

    /// Gas `u` (x-face field) at each particle.
    pub fn interpolate_x_face(&self, field: &[f64], out: &mut [f64]) {
        interpolate(&self.x_face, field, out);
    }
    /// Gas `v` (y-face field) at each particle.
    pub fn interpolate_y_face(&self, field: &[f64], out: &mut [f64]) {
        interpolate(&self.y_face, field, out);
    }
    /// A cell-centred field (voidage, pressure) at each particle.
    pub fn interpolate_cell(&self, field: &[f64], out: &mut [f64]) {
        interpolate(&self.cell, field, out);
    }
}

fn interpolate(stencils: &[Stencil], field: &[f64], out: &mut [f64]) {
    assert_eq!(stencils.len(), out.len(), "one output per particle");
    for (value, stencil) in out.iter_mut().zip(stencils) {
        *value = stencil.apply(field);
    }
}

/// Gradient of a cell-centred pressure (or any cell field) at the cell centres
/// [Pa/m]: central differences, periodic in `y`; in the wall columns the one-sided
/// difference to the neighbouring column (both exact for linear fields). For the
/// periodic pipe pass the periodic part `p'`; the mean driving gradient `-G` is added by
/// the caller (docs/model.md §3.4). With `nx = 1` the x-gradient is 0.
pub fn pressure_gradient_at_cells(
    grid: &Grid,
    pressure: &[f64],
    gradient_x: &mut [f64],
    gradient_y: &mut [f64],
) {
    let n = grid.cell_count();
    assert!(pressure.len() == n && gradient_x.len() == n && gradient_y.len() == n);
    for j in 0..grid.ny {
        let (south, north) = (grid.south(j), grid.north(j));
        for i in 0..grid.nx {
            let (west, east) = (i.saturating_sub(1), (i + 1).min(grid.nx - 1));
            let span = (east - west) as f64 * grid.dx;
            let c = grid.cell(i, j);
            gradient_x[c] = if east > west {
                (pressure[grid.cell(east, j)] - pressure[grid.cell(west, j)]) / span
            } else {
                0.0
            };
            gradient_y[c] =
                (pressure[grid.cell(i, north)] - pressure[grid.cell(i, south)]) / (2.0 * grid.dy);
        }
    }
}
