//! Cell list: square-ish cells at least one interaction range wide, so every pair that
//! can touch within a step sits in the same or adjacent cells (periodic images across
//! `y = 0 / H` included).

use super::{Container, Particles};

/// Cell list over the container, rebuilt by counting sort (no allocation after setup).
#[derive(Debug, Clone)]
pub struct CellList {
    /// Cells across the pipe.
    pub columns: usize,
    /// Cells along the pipe.
    pub rows: usize,
    /// Cell width \[m\].
    pub cell_width: f64,
    /// Cell height \[m\].
    pub cell_height: f64,
    periodic: bool,
    /// `start[c]..start[c + 1]` indexes `members` for cell `c`.
    start: Vec<u32>,
    /// Particle slots sorted by cell.
    members: Vec<u32>,
    /// Cell of each particle slot.
    cell_of: Vec<u32>,
}

impl CellList {
    /// Cells no smaller than `range` \[m\] in both directions, for `count` particles.
    pub fn new(container: &Container, range: f64, count: usize) -> Self {
        let columns = ((container.width / range).floor() as usize).max(1);
        let rows = ((container.height / range).floor() as usize).max(1);
        CellList {
            columns,
            rows,
            cell_width: container.width / columns as f64,
            cell_height: container.height / rows as f64,
            periodic: container.is_periodic(),
            start: vec![0; columns * rows + 1],
            members: vec![0; count],
            cell_of: vec![0; count],
        }
    }

    /// Smallest distance at which two particles in non-adjacent cells can be \[m\].
    pub fn range(&self) -> f64 {
        self.cell_width.min(self.cell_height)
    }

    /// Cell index of a position (positions just outside the box go to the edge cells).
    #[inline]
    fn locate(&self, x: f64, y: f64) -> u32 {
        let (column, row) = self.column_and_row(x, y);
        (row * self.columns + column) as u32
    }

    /// Column and row of the cell of a position (positions just outside the box go to
    /// the edge cells).
    #[inline]
    fn column_and_row(&self, x: f64, y: f64) -> (usize, usize) {
        (self.column_at(x), self.row_at(y))
    }

    /// Cell column of a position across the pipe `x` \[m\] (edge columns just outside).
    #[inline]
    pub fn column_at(&self, x: f64) -> usize {
        ((x / self.cell_width) as isize).clamp(0, self.columns as isize - 1) as usize
    }

    /// Cell row of a position along the pipe `y` \[m\] (edge rows just outside).
    #[inline]
    pub fn row_at(&self, y: f64) -> usize {
        ((y / self.cell_height) as isize).clamp(0, self.rows as isize - 1) as usize
    }

    /// The column and row of every position `(x[k], y[k])`, packed as
    /// `row << 16 | column` into `out` (exactly [`Self::column_at`] and
    /// [`Self::row_at`]); false, with `out` untouched, if the grid has 2^16 columns or
    /// rows or more. On x86-64 two positions at a time, divisions side by side.
    pub fn pack_columns_and_rows(&self, x: &[f64], y: &[f64], out: &mut Vec<u32>) -> bool {
        if self.columns > 1 << 16 || self.rows > 1 << 16 {
            return false;
        }
        let n = x.len().min(y.len());
        out.clear();
        out.resize(n, 0);
        let (x, y) = (&x[..n], &y[..n]);
        let pack = |column: usize, row: usize| (row << 16 | column) as u32;
        #[cfg(target_arch = "x86_64")]
        {
            let mut twos = out.chunks_exact_mut(2);
            for ((o, x), y) in (&mut twos).zip(x.chunks_exact(2)).zip(y.chunks_exact(2)) {
                let packed = self.packed_two([x[0], x[1]], [y[0], y[1]]);
                (o[0], o[1]) = (packed as u32, (packed >> 32) as u32);
            }
            let done = n - twos.into_remainder().len();
            for k in done..n {
                out[k] = pack(self.column_at(x[k]), self.row_at(y[k]));
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        for k in 0..n {
            out[k] = pack(self.column_at(x[k]), self.row_at(y[k]));
        }
        true
    }

    /// Two packed `row << 16 | column` (low, high 32 bits) with SSE2 (part of every
    /// x86-64 processor). `(q as isize).clamp(0, m)` equals the truncation of `q` clamped
    /// to `[0, m]` in floating point, NaN going to 0 as `as` sends it: `max_pd(q, 0)`
    /// returns its second operand for NaN.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn packed_two(&self, x: [f64; 2], y: [f64; 2]) -> u64 {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of every x86-64 processor (the target's baseline); the
        // operations touch registers only.
        unsafe {
            let index = |v: [f64; 2], size: f64, count: usize| {
                let q = _mm_div_pd(_mm_set_pd(v[1], v[0]), _mm_set1_pd(size));
                let clamped = _mm_min_pd(
                    _mm_max_pd(q, _mm_setzero_pd()),
                    _mm_set1_pd((count - 1) as f64),
                );
                _mm_cvttpd_epi32(clamped)
            };
            let columns = index(x, self.cell_width, self.columns);
            let rows = index(y, self.cell_height, self.rows);
            _mm_cvtsi128_si64(_mm_or_si128(_mm_slli_epi32(rows, 16), columns)) as u64
        }
    }

    /// Row-major cell index of a position (positions just outside go to the edge cells).
    #[inline]
    pub fn cell_at(&self, x: f64, y: f64) -> u32 {
        self.locate(x, y)
    }

    /// Sorts the particles into cells.
    pub fn build(&mut self, particles: &Particles) {
        let n = particles.len();
        self.cell_of.resize(n, 0);
        for k in 0..n {
            self.cell_of[k] = self.locate(particles.x[k], particles.y[k]);
        }
        let cells = self.cell_count();
        crate::periodic::sort_by_cell(&self.cell_of, cells, &mut self.start, &mut self.members);
    }

    /// Number of cells.
    pub fn cell_count(&self) -> usize {
        self.columns * self.rows
    }
    /// Cell of particle slot `k` at the last build.
    #[inline]
    pub fn cell_of(&self, k: usize) -> usize {
        self.cell_of[k] as usize
    }
    /// Positions in [`Self::sorted_slots`] of the particles of cell `c`.
    #[inline]
    pub fn span(&self, c: usize) -> std::ops::Range<usize> {
        self.start[c] as usize..self.start[c + 1] as usize
    }
    /// Cell starts: cell `c` is `starts()[c]..starts()[c + 1]` of [`Self::sorted_slots`]
    /// (one entry more than cells).
    #[inline]
    pub fn starts(&self) -> &[u32] {
        &self.start
    }
    /// All particle slots, sorted by cell.
    #[inline]
    pub fn sorted_slots(&self) -> &[u32] {
        &self.members
    }
    /// Particle slots in cell `c`.
    #[inline]
    pub fn members(&self, c: usize) -> &[u32] {
        &self.members[self.start[c] as usize..self.start[c + 1] as usize]
    }

    /// The distinct cells of the 3 x 3 block around cell `c` (periodic rows wrap),
    /// written into `out`; returns how many.
    #[inline]
    pub fn neighbourhood(&self, c: usize, out: &mut [usize; 9]) -> usize {
        let (column, row) = (c % self.columns, c / self.columns);
        let mut rows = [row; 3];
        let mut row_count = 1;
        if self.periodic {
            let below = if row == 0 { self.rows - 1 } else { row - 1 };
            let above = if row + 1 == self.rows { 0 } else { row + 1 };
            for r in [below, above] {
                if !rows[..row_count].contains(&r) {
                    rows[row_count] = r;
                    row_count += 1;
                }
            }
        } else {
            if row > 0 {
                rows[row_count] = row - 1;
                row_count += 1;
            }
            if row + 1 < self.rows {
                rows[row_count] = row + 1;
                row_count += 1;
            }
        }
        let first = column.saturating_sub(1);
        let last = (column + 1).min(self.columns - 1);
        let mut count = 0;
        for &r in &rows[..row_count] {
            for col in first..=last {
                out[count] = r * self.columns + col;
                count += 1;
            }
        }
        count
    }

    /// Whether [`Self::forward_neighbourhood`] visits every pair of adjacent cells
    /// exactly once (it needs at least 3 rows when periodic).
    pub fn half_stencil_exact(&self) -> bool {
        !self.periodic || self.rows >= 3
    }

    /// The "forward" half of the 3 x 3 block around cell `c`: east, and the three cells
    /// of the row above (periodic rows wrap). With the cell itself, each pair of
    /// adjacent cells is visited once when [`Self::half_stencil_exact`].
    #[inline]
    pub fn forward_neighbourhood(&self, c: usize, out: &mut [usize; 4]) -> usize {
        self.forward_neighbourhood_at(c % self.columns, c / self.columns, out)
    }

    /// [`Self::forward_neighbourhood`] of the cell at `(column, row)`.
    #[inline]
    pub fn forward_neighbourhood_at(
        &self,
        column: usize,
        row: usize,
        out: &mut [usize; 4],
    ) -> usize {
        let c = row * self.columns + column;
        let mut count = 0;
        if column + 1 < self.columns {
            out[count] = c + 1;
            count += 1;
        }
        let above = if row + 1 < self.rows {
            row + 1
        } else if self.periodic {
            0
        } else {
            return count;
        };
        let first = column.saturating_sub(1);
        let last = (column + 1).min(self.columns - 1);
        for col in first..=last {
            out[count] = above * self.columns + col;
            count += 1;
        }
        count
    }

    /// Heap bytes held by the cell list per particle.
    pub fn bytes_per_particle(&self, count: usize) -> f64 {
        (4 * (self.start.capacity() + self.members.capacity() + self.cell_of.capacity())) as f64
            / count.max(1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::{Axial, Random};

    #[test]
    fn packed_columns_and_rows_are_those_of_column_at_and_row_at() {
        // Random positions, cell edges to the last bit either side, positions outside
        // the box, infinities and NaN, in odd and even counts (the paired path and its
        // remainder).
        let container = Container {
            width: 0.06,
            height: 0.9,
            axial: Axial::Closed,
        };
        let cells = CellList::new(&container, 0.00375, 0);
        let mut random = Random::new(5);
        let mut values = vec![
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            -0.0,
            0.0,
            -1e-3,
            2.0,
        ];
        for k in 0..=cells.rows {
            let edge = k as f64 * cells.cell_height;
            let width_edge = (k % (cells.columns + 1)) as f64 * cells.cell_width;
            for v in [edge, width_edge] {
                values.extend([
                    v,
                    f64::from_bits(v.to_bits() + 1),
                    f64::from_bits(v.to_bits().max(1) - 1),
                ]);
            }
        }
        values.extend((0..2001).map(|_| random.uniform(-0.01, 0.91)));
        let (x, y): (Vec<f64>, Vec<f64>) = (
            values.iter().rev().map(|v| v * 0.07).collect(),
            values.clone(),
        );
        for n in [x.len(), x.len() - 1] {
            let mut packed = Vec::new();
            assert!(cells.pack_columns_and_rows(&x[..n], &y[..n], &mut packed));
            assert_eq!(packed.len(), n);
            for k in 0..n {
                let expected = (cells.row_at(y[k]) << 16 | cells.column_at(x[k])) as u32;
                assert_eq!(packed[k], expected, "x = {:e}, y = {:e}", x[k], y[k]);
            }
        }
    }

    #[test]
    fn neighbourhoods_find_every_pair_within_range_periodic_and_closed() {
        // Brute force over all pairs: each pair closer than the cell range must be in
        // the 3 x 3 neighbourhood of one another's cell (minimum image along y).
        for axial in [Axial::Periodic, Axial::Closed] {
            let container = Container {
                width: 0.06,
                height: 0.03,
                axial,
            };
            let mut random = Random::new(3);
            let mut p = Particles::default();
            for _ in 0..400 {
                p.push(
                    random.uniform(0.0, 0.06),
                    random.uniform(0.0, 0.03),
                    0.0,
                    0.0,
                );
            }
            let mut cells = CellList::new(&container, 0.00375, p.len());
            cells.build(&p);
            let mut found = 0;
            let mut expected = 0;
            let mut neighbours = [0; 9];
            for a in 0..p.len() {
                let count = cells.neighbourhood(cells.cell_of(a), &mut neighbours);
                for b in 0..p.len() {
                    if a == b {
                        continue;
                    }
                    let dy = container.nearest_image(p.y[a] - p.y[b]);
                    let close = (p.x[a] - p.x[b]).hypot(dy) < cells.range();
                    let listed = neighbours[..count]
                        .iter()
                        .any(|&c| cells.members(c).contains(&(b as u32)));
                    expected += close as usize;
                    found += (close && listed) as usize;
                }
            }
            assert!(expected > 100);
            assert_eq!(found, expected, "{axial:?}");
        }
    }
}
