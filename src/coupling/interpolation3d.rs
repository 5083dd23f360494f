//! Weights between each sphere and the 3-D staggered grid ([`Grid3`]): trilinear
//! (cloud-in-cell) stencils of eight nodes, the 3-D form of
//! [`super::interpolation`] (docs/model.md §4.2, §10).
//!
//! Four stencils per sphere:
//! - x-faces (gas `u`, at `(i dx, (j + 1/2) dy, (k + 1/2) dz)`),
//! - z-faces (gas `w`, at `((i + 1/2) dx, (j + 1/2) dy, k dz)`),
//! - y-faces (gas `v`, axial, at `((i + 1/2) dx, j dy, (k + 1/2) dz)`),
//! - cell centres (voidage, pressure).
//!
//! The weights are products of the three axes' linear weights, so they sum to 1 and
//! reproduce any field linear in `x`, `y` and `z`; one set serves both directions, which
//! makes the exchange conservative ([`super::exchange3d`]). The axis is periodic. Across
//! the pipe each axis is treated as the slice's `x` ([`super::interpolation`]): a node
//! set centred in the cells takes the nearest layer only within half a cell of a wall
//! (constant extrapolation); the faces normal to a wall include the wall faces, where
//! the gas velocity is zero ([`WallTreatment::NoSlip`]). In the round pipe a stencil
//! may reach nodes outside the pipe's open part; the gas holds zero velocity there and
//! the share of the reaction that lands on them is passed to the wall (as the slice's
//! wall faces).

use super::interpolation::{
    centred_bounded_pair, face_bounded_pair, periodic_pair, Pair, WallTreatment,
};
use super::wrap_axial3;
use crate::grid3d::Grid3;

/// Eight nodes of one staggered field and their weights.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stencil8 {
    /// Node indices (into the field's array).
    pub index: [usize; 8],
    /// Weights, summing to 1.
    pub weight: [f64; 8],
}

impl Stencil8 {
    /// `sum_n w_n field[index_n]`.
    #[inline]
    pub fn apply(&self, field: &[f64]) -> f64 {
        let mut sum = 0.0;
        for (w, &f) in self.weight.iter().zip(&self.index) {
            sum += w * field[f];
        }
        sum
    }
}

/// The trilinear stencil of three axis pairs, nodes numbered by `node(i, k, j)`.
#[inline]
fn trilinear(
    px: Pair,
    pz: Pair,
    py: Pair,
    node: impl Fn(usize, usize, usize) -> usize,
) -> Stencil8 {
    let xs = [(px.first, 1.0 - px.fraction), (px.second, px.fraction)];
    let zs = [(pz.first, 1.0 - pz.fraction), (pz.second, pz.fraction)];
    let ys = [(py.first, 1.0 - py.fraction), (py.second, py.fraction)];
    let mut stencil = Stencil8::default();
    let mut n = 0;
    for &(j, wy) in &ys {
        for &(k, wz) in &zs {
            for &(i, wx) in &xs {
                stencil.index[n] = node(i, k, j);
                stencil.weight[n] = wx * wz * wy;
                n += 1;
            }
        }
    }
    stencil
}

/// The four stencils of one sphere at `(x, y, z)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SphereStencils {
    /// To the x-faces (u).
    pub x_face: Stencil8,
    /// To the z-faces (w).
    pub z_face: Stencil8,
    /// To the y-faces (v, axial).
    pub y_face: Stencil8,
    /// To the cell centres.
    pub cell: Stencil8,
}

/// The stencils of a sphere centred at `(x, y, z)`.
///
/// ```
/// use plugflow::coupling::interpolation3d::stencils;
/// use plugflow::grid3d::{Grid3, Shape};
/// let grid = Grid3::new(6, 6, 45, 0.06, 0.9, Shape::Square).unwrap();
/// // At a cell centre the cell stencil is that cell alone.
/// let s = stencils(&grid, 0.025, 0.11, 0.035);
/// assert_eq!(s.cell.index[0], grid.cell(2, 3, 5));
/// assert!((s.cell.weight[0] - 1.0).abs() < 1e-12);
/// ```
pub fn stencils(grid: &Grid3, x: f64, y: f64, z: f64) -> SphereStencils {
    let (sx, sz) = (x / grid.dx, z / grid.dz);
    let sy = wrap_axial3(grid, y) / grid.dy;
    let wall = WallTreatment::NoSlip;
    let (x_face, x_centre) = (
        face_bounded_pair(sx, grid.nx, wall),
        centred_bounded_pair(sx, grid.nx),
    );
    let (z_face, z_centre) = (
        face_bounded_pair(sz, grid.nz, wall),
        centred_bounded_pair(sz, grid.nz),
    );
    let (y_face, y_centre) = (
        periodic_pair(sy, 0.0, grid.ny),
        periodic_pair(sy, 0.5, grid.ny),
    );
    SphereStencils {
        x_face: trilinear(x_face, z_centre, y_centre, |i, k, j| grid.x_face(i, k, j)),
        z_face: trilinear(x_centre, z_face, y_centre, |i, k, j| grid.z_face(i, k, j)),
        y_face: trilinear(x_centre, z_centre, y_face, |i, k, j| grid.y_face(i, k, j)),
        cell: trilinear(x_centre, z_centre, y_centre, |i, k, j| grid.cell(i, k, j)),
    }
}

/// The stencils of every sphere, recomputed from the positions each coupling step
/// (no allocation once sized).
#[derive(Debug, Clone, Default)]
pub struct InterpolationWeights3 {
    stencils: Vec<SphereStencils>,
}

impl InterpolationWeights3 {
    /// Recomputes the stencils for spheres at `x, y, z`.
    pub fn update(&mut self, grid: &Grid3, x: &[f64], y: &[f64], z: &[f64]) {
        assert!(
            x.len() == y.len() && y.len() == z.len(),
            "one position per sphere"
        );
        self.stencils.resize(x.len(), SphereStencils::default());
        for (k, s) in self.stencils.iter_mut().enumerate() {
            *s = stencils(grid, x[k], y[k], z[k]);
        }
    }

    /// The stencils of the last update, one per sphere.
    pub fn all(&self) -> &[SphereStencils] {
        &self.stencils
    }
}
