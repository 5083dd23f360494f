//! Staggered finite-volume grid of the 2-D pipe (Patankar 1980, ch. 6).
//!
//! The pipe is `0 <= x <= W` (walls) by `0 <= y < H` (periodic). It is cut into
//! `nx x ny` cells of `dx x dy`; the 2-D control volume is given the thickness of one
//! particle diameter, `V_cell = dx dy d_p` (docs/model.md §1.2, §3.2).
//!
//! Where each field lives:
//! - cell centres `(i, j)`: pressure `p`, voidage `eps`; index `j * nx + i`;
//! - x-faces `(i, j)`, `i = 0..=nx`: horizontal velocity `u`; **x-face `i` is the west
//!   (left) face of cell `i`**; faces `0` and `nx` are the walls; index `j * (nx + 1) + i`;
//! - y-faces `(i, j)`, `j = 0..ny`: vertical velocity `v`; **y-face `j` is the south
//!   (lower) face of cell `j`**; y-face `0` sits at `y = 0 = H` (periodic), so there are
//!   `ny` of them per column; index `j * nx + i`.
//!
//! ```text
//!   y
//!   ^        v(i,j+1)
//!   |     +----^----+
//!   |     |         |
//!   |  u(i,j) p(i,j) u(i+1,j)
//!   |     >    o    >
//!   |     |         |
//!   |     +----^----+
//!   |        v(i,j)
//!   +-------------------> x
//! ```

/// Geometry and indexing of the staggered grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Cells across the pipe.
    pub nx: usize,
    /// Cells along the pipe.
    pub ny: usize,
    /// Pipe width W \[m\].
    pub width: f64,
    /// Periodic pipe length H \[m\].
    pub height: f64,
    /// Thickness of the 2-D control volume (one particle diameter) \[m\].
    pub depth: f64,
    /// Cell width dx = W / nx \[m\].
    pub dx: f64,
    /// Cell height dy = H / ny \[m\].
    pub dy: f64,
}

impl Grid {
    pub fn new(nx: usize, ny: usize, width: f64, height: f64, depth: f64) -> Self {
        assert!(nx >= 1 && ny >= 3, "grid needs nx >= 1 and ny >= 3");
        Grid {
            nx,
            ny,
            width,
            height,
            depth,
            dx: width / nx as f64,
            dy: height / ny as f64,
        }
    }

    /// Number of cells, `nx * ny`.
    pub fn cell_count(&self) -> usize {
        self.nx * self.ny
    }
    /// Number of x-faces, `(nx + 1) * ny` (walls included).
    pub fn x_face_count(&self) -> usize {
        (self.nx + 1) * self.ny
    }
    /// Number of y-faces, `nx * ny` (periodic).
    pub fn y_face_count(&self) -> usize {
        self.nx * self.ny
    }

    /// Index of cell `(i, j)`.
    #[inline]
    pub fn cell(&self, i: usize, j: usize) -> usize {
        j * self.nx + i
    }
    /// Index of x-face `(i, j)`, the west face of cell `(i, j)`.
    #[inline]
    pub fn x_face(&self, i: usize, j: usize) -> usize {
        j * (self.nx + 1) + i
    }
    /// Index of y-face `(i, j)`, the south face of cell `(i, j)`.
    #[inline]
    pub fn y_face(&self, i: usize, j: usize) -> usize {
        j * self.nx + i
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

    /// Volume of one cell, `dx dy d_p` [m^3].
    pub fn cell_volume(&self) -> f64 {
        self.dx * self.dy * self.depth
    }
    /// Volume of the whole pipe, `W H d_p` [m^3].
    pub fn volume(&self) -> f64 {
        self.width * self.height * self.depth
    }

    /// Centre of cell `(i, j)` \[m\].
    pub fn cell_centre(&self, i: usize, j: usize) -> (f64, f64) {
        ((i as f64 + 0.5) * self.dx, (j as f64 + 0.5) * self.dy)
    }
    /// Wraps an axial position into `[0, H)`.
    #[inline]
    pub fn wrap_y(&self, y: f64) -> f64 {
        crate::periodic::wrap(y, self.height)
    }
}

/// Row `j` of a field stored `width` values per row (`nx` for cells and y-faces,
/// `nx + 1` for x-faces): lets the loops over a row index without bounds checks.
#[inline]
pub fn row(field: &[f64], width: usize, j: usize) -> &[f64] {
    &field[j * width..(j + 1) * width]
}

/// Mutable row `j` of a field stored `width` values per row (see [`row`]).
#[inline]
pub fn row_mut(field: &mut [f64], width: usize, j: usize) -> &mut [f64] {
    &mut field[j * width..(j + 1) * width]
}

/// `f(i, &mut out[i])` for every `i`. Passed as its own argument, `out` is known not to
/// overlap what `f` reads, so a short loop (a grid row) runs without the overlap checks
/// that a slice taken from a struct field would need.
#[inline(always)]
pub fn update_each(out: &mut [f64], mut f: impl FnMut(usize, &mut f64)) {
    for (i, value) in out.iter_mut().enumerate() {
        f(i, value);
    }
}

/// [`update_each`] for two outputs of the same length, `f(i, &mut first[i], &mut
/// second[i])`.
#[inline(always)]
pub fn update_each_pair(
    first: &mut [f64],
    second: &mut [f64],
    mut f: impl FnMut(usize, &mut f64, &mut f64),
) {
    for (i, (a, b)) in first.iter_mut().zip(second.iter_mut()).enumerate() {
        f(i, a, b);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_grid_has_13_by_91_staggered_points() {
        // docs/model.md §1.2: 6 x 45 cells, 13 x 91 staggered grid points (cell centres +
        // faces).
        let g = Grid::new(6, 45, 0.06, 0.9, 0.003);
        assert_eq!(2 * g.nx + 1, 13);
        assert_eq!(2 * g.ny + 1, 91);
        assert!((g.dx - 0.01).abs() < 1e-15 && (g.dy - 0.02).abs() < 1e-15);
        assert_eq!(g.x_face_count(), 7 * 45);
        assert_eq!(g.north(44), 0);
        assert_eq!(g.south(0), 44);
        assert!((g.wrap_y(-0.1) - 0.8).abs() < 1e-15);
    }
}
