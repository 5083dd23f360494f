//! Verlet neighbour list for the simplified scheme (Verlet, Phys. Rev. 159 (1967) 98;
//! Allen & Tildesley, "Computer Simulation of Liquids", §5.3): every pair closer than
//! `d_p + skin` when the list is built, reused while no pair left out can have come
//! within reach of a contact.
//!
//! Validity: a pair left out was at least `d_p + skin` apart at the build. Since then
//! the pair has closed in by at most `|dr_a - dr_b| <= sqrt(R_x^2 + R_y^2)`, with `R_x`,
//! `R_y` the ranges (largest minus smallest) of the particles' displacements since the
//! build; the common motion of a falling bed drops out. The pair search rejects pairs
//! farther apart than `d_p + 2 v_max h`, so a left-out pair would have been rejected as
//! long as `sqrt(R_x^2 + R_y^2) + 2 v_max h < skin` (checked with a 10 % margin). The
//! search therefore finds exactly what a full search would, whenever the list is built.
//!
//! Order: pairs are stored as `(a, b)`, `a < b`, sorted by `a` then `b`, so the order of
//! the pairs found (which sets the order of overlap separation) depends only on the
//! particle state, not on when the list was built; a resumed run stays bit-identical.

use crate::particles::{CellList, Container, Particles};

/// Pairs within `d_p + skin` at the last build, and the positions of that build.
#[derive(Debug, Clone, Default)]
pub(crate) struct NeighbourList {
    /// Pairs `(a, b)`, `a < b`, in increasing order.
    pairs: Vec<(u32, u32)>,
    /// Positions at the build \[m\].
    x0: Vec<f64>,
    y0: Vec<f64>,
    /// Partners of one particle during the build.
    partners: Vec<u32>,
    built: bool,
}

impl NeighbourList {
    /// Empty list with room for `count` particles.
    pub(crate) fn with_capacity(count: usize) -> Self {
        NeighbourList {
            pairs: Vec::with_capacity(3 * count),
            x0: Vec::with_capacity(count),
            y0: Vec::with_capacity(count),
            partners: Vec::with_capacity(16),
            built: false,
        }
    }

    /// The pairs, `a < b`, in increasing order.
    #[inline]
    pub(crate) fn pairs(&self) -> &[(u32, u32)] {
        &self.pairs
    }

    /// Whether the list must be built again before a sub-step in which a pair can close
    /// in by `reach` \[m\] (`2 v_max h`), for the pair search to stay exact.
    pub(crate) fn is_stale(
        &self,
        p: &Particles,
        container: &Container,
        skin: f64,
        reach: f64,
    ) -> bool {
        let n = p.len();
        if !self.built || self.x0.len() != n {
            return true;
        }
        let (mut low_x, mut high_x, mut low_y, mut high_y) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        let moves = p.x[..n].iter().zip(&self.x0[..n]);
        for ((x, x0), (y, y0)) in moves.zip(p.y[..n].iter().zip(&self.y0[..n])) {
            let (dx, dy) = (x - x0, container.nearest_image(y - y0));
            (low_x, high_x) = (low_x.min(dx), high_x.max(dx));
            (low_y, high_y) = (low_y.min(dy), high_y.max(dy));
        }
        let closing = (high_x - low_x).hypot(high_y - low_y);
        let fresh = closing + reach < 0.9 * skin; // false for NaN
        !fresh
    }

    /// Builds the list from `cells` (built from `p`): each particle's partners of higher
    /// slot within `range` \[m\] in its 3 x 3 block of cells (minimum image along y).
    pub(crate) fn build(
        &mut self,
        p: &Particles,
        cells: &CellList,
        container: &Container,
        range: f64,
    ) {
        let n = p.len();
        self.x0.clear();
        self.x0.extend_from_slice(&p.x[..n]);
        self.y0.clear();
        self.y0.extend_from_slice(&p.y[..n]);
        self.pairs.clear();
        let range_squared = range * range;
        let mut neighbours = [0usize; 9];
        for a in 0..n {
            let count = cells.neighbourhood(cells.cell_of(a), &mut neighbours);
            self.partners.clear();
            for &cell in &neighbours[..count] {
                for &b in cells.members(cell) {
                    if b as usize <= a {
                        continue;
                    }
                    let k = b as usize;
                    let dx = p.x[a] - p.x[k];
                    let dy = container.nearest_image(p.y[a] - p.y[k]);
                    if dx * dx + dy * dy < range_squared {
                        self.partners.push(b);
                    }
                }
            }
            self.partners.sort_unstable();
            let a = a as u32;
            self.pairs.extend(self.partners.iter().map(|&b| (a, b)));
        }
        self.built = true;
    }

    /// Forces a build before the next use.
    pub(crate) fn invalidate(&mut self) {
        self.built = false;
    }

    /// Heap bytes (capacity included).
    pub(crate) fn bytes(&self) -> usize {
        8 * (self.pairs.capacity() + self.x0.capacity() + self.y0.capacity())
            + 4 * self.partners.capacity()
    }
}
