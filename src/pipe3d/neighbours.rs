//! Verlet neighbour list of the spheres in a 3-D pipe.
//!
//! Built from a cell list whose cells are at least `d_p + skin` wide, it holds every
//! pair closer than `d_p + skin` at the build, each once. It stays valid while
//! `2 max|displacement| + reach <= skin`, where `reach` bounds how far two spheres close
//! in within the coming sub-step: a pair left out was at least `d_p + skin` apart and
//! cannot touch before then. The stepper checks that before every sub-step and rebuilds
//! when it fails, so the list always holds every pair that can touch; which pairs
//! collide never depends on when it was built (the candidates are sorted by time).
//!
//! Cells are numbered axial layer by axial layer, `(j nz + k) nx + i`, so a slab of
//! the pipe is a range of cells.

use super::geometry::Pipe3;
use super::particles::Spheres;

/// The pairs within reach, and the positions they were found at.
#[derive(Debug, Clone, Default)]
pub struct NeighbourList {
    pairs: Vec<(u32, u32)>,
    /// Positions at the build.
    built_at: [Vec<f64>; 3],
    /// Cells across (x, z) and along (y); cell sizes.
    cells: [usize; 3],
    size: [f64; 3],
    /// `start[c]..start[c + 1]` indexes `members` for cell `c`.
    start: Vec<u32>,
    members: Vec<u32>,
    cell_of: Vec<u32>,
    skin: f64,
    valid: bool,
    /// Largest `|displacement - common_shift|` since the build \[m\].
    largest_displacement: f64,
    /// The common displacement `u` since the build \[m\].
    common_shift: [f64; 3],
}

impl NeighbourList {
    /// The pairs found at the last build.
    #[inline]
    pub fn pairs(&self) -> &[(u32, u32)] {
        &self.pairs
    }

    /// Skin of the last build \[m\].
    pub fn skin(&self) -> f64 {
        self.skin
    }

    /// Forgets the list: the next check rebuilds it.
    pub fn invalidate(&mut self) {
        self.valid = false;
    }

    /// Whether the list still holds every pair that can touch within `reach` \[m\] of
    /// relative closing: `2 max|displacement - u| + reach <= skin`, the displacements
    /// since the build as last reported by [`Self::track`].
    pub fn holds(&self, count: usize, reach: f64) -> bool {
        self.valid
            && self.built_at[0].len() == count
            && 2.0 * self.largest_displacement + reach <= self.skin
    }

    /// The positions of the build, and the common displacement `u` since then \[m\].
    pub fn reference(&self) -> ([&[f64]; 3], [f64; 3]) {
        let [x, y, z] = &self.built_at;
        ([x, y, z], self.common_shift)
    }

    /// After a sub-step in which the spheres moved with mean velocity `mean` for `h`:
    /// `u += mean h`; the largest `|displacement - u|` (before this shift, measured by
    /// the caller in the same pass as the flight) is `largest` \[m\]. Any common `u`
    /// bounds `|d_a - d_b| <= |d_a - u| + |d_b - u|`; following the mean keeps a load
    /// falling as one from rebuilding for its fall alone.
    pub fn track(&mut self, largest: f64, mean: [f64; 3], h: f64) {
        self.largest_displacement = largest;
        for (u, v) in self.common_shift.iter_mut().zip(mean) {
            *u += v * h;
        }
    }

    /// Rebuilds the list of pairs closer than `diameter + skin` \[m\].
    pub fn build(&mut self, pipe: &Pipe3, s: &Spheres, diameter: f64, skin: f64) {
        let range = diameter + skin;
        let across = ((pipe.width / range).floor() as usize).max(1);
        let along = ((pipe.height / range).floor() as usize).max(1);
        self.cells = [across, along, across];
        self.size = [
            pipe.width / across as f64,
            pipe.height / along as f64,
            pipe.width / across as f64,
        ];
        self.skin = skin;
        self.sort_into_cells(s);
        self.pairs.clear();
        let reach2 = range * range;
        let mut neighbours = [0usize; 27];
        for c in 0..self.cell_count() {
            let own = self.span(c);
            if own.is_empty() {
                continue; // most of a long pipe's cells
            }
            let count = self.forward_neighbours(pipe, c, &mut neighbours);
            for (slot, &a) in self.members[own.clone()].iter().enumerate() {
                let a = a as usize;
                let close = |b: usize| {
                    let dx = s.x[a] - s.x[b];
                    let dy = pipe.nearest_image(s.y[a] - s.y[b]);
                    let dz = s.z[a] - s.z[b];
                    dx * dx + dy * dy + dz * dz < reach2
                };
                for &b in &self.members[own.start + slot + 1..own.end] {
                    if close(b as usize) {
                        self.pairs.push((a as u32, b));
                    }
                }
                for &other in &neighbours[..count] {
                    for &b in &self.members[self.span(other)] {
                        if close(b as usize) {
                            self.pairs.push((a as u32, b));
                        }
                    }
                }
            }
        }
        for (axis, v) in self.built_at.iter_mut().zip([&s.x, &s.y, &s.z]) {
            axis.clear();
            axis.extend_from_slice(v);
        }
        self.valid = true;
        self.largest_displacement = 0.0;
        self.common_shift = [0.0; 3];
    }

    /// Bytes held (capacity).
    pub fn bytes(&self) -> usize {
        self.pairs.capacity() * 8
            + self
                .built_at
                .iter()
                .map(|v| v.capacity() * 8)
                .sum::<usize>()
            + (self.start.capacity() + self.members.capacity() + self.cell_of.capacity()) * 4
    }

    fn cell_count(&self) -> usize {
        self.cells[0] * self.cells[1] * self.cells[2]
    }

    #[inline]
    fn span(&self, c: usize) -> std::ops::Range<usize> {
        self.start[c] as usize..self.start[c + 1] as usize
    }

    /// Cell of a position; positions on or just past an edge go to the edge cell.
    #[inline]
    fn locate(&self, x: f64, y: f64, z: f64) -> usize {
        let index =
            |s: f64, axis: usize| ((s / self.size[axis]) as usize).min(self.cells[axis] - 1);
        let (i, j, k) = (
            index(x.max(0.0), 0),
            index(y.max(0.0), 1),
            index(z.max(0.0), 2),
        );
        (j * self.cells[2] + k) * self.cells[0] + i
    }

    /// Counting sort of the slots by cell (slots ascending within a cell).
    fn sort_into_cells(&mut self, s: &Spheres) {
        let n = s.len();
        self.start.clear();
        self.start.resize(self.cell_count() + 1, 0);
        self.cell_of.resize(n, 0);
        self.members.resize(n, 0);
        for k in 0..n {
            let c = self.locate(s.x[k], s.y[k], s.z[k]);
            self.cell_of[k] = c as u32;
            self.start[c + 1] += 1;
        }
        for c in 1..self.start.len() {
            self.start[c] += self.start[c - 1];
        }
        // Fill from the back, so that slots stay ascending within a cell; each
        // start[c + 1] ends at the beginning of cell c, then shifts back.
        for k in (0..n).rev() {
            let c = self.cell_of[k] as usize + 1;
            self.start[c] -= 1;
            self.members[self.start[c] as usize] = k as u32;
        }
        let cells = self.start.len() - 1;
        self.start.copy_within(1..=cells, 0);
        self.start[cells] = n as u32;
    }

    /// The distinct cells adjacent to `c` (26-neighbourhood, the axis periodic) with a
    /// larger index, so each pair of cells is visited once.
    fn forward_neighbours(&self, pipe: &Pipe3, c: usize, out: &mut [usize; 27]) -> usize {
        let [nx, ny, nz] = self.cells;
        let (i, k, j) = (c % nx, (c / nx) % nz, c / (nx * nz));
        let mut count = 0;
        for dj in [-1isize, 0, 1] {
            let row = j as isize + dj;
            let row = if pipe.is_periodic() {
                row.rem_euclid(ny as isize)
            } else if (0..ny as isize).contains(&row) {
                row
            } else {
                continue;
            } as usize;
            for dk in [-1isize, 0, 1] {
                let layer = k as isize + dk;
                if !(0..nz as isize).contains(&layer) {
                    continue;
                }
                for di in [-1isize, 0, 1] {
                    let column = i as isize + di;
                    if !(0..nx as isize).contains(&column) {
                        continue;
                    }
                    let other = (row * nz + layer as usize) * nx + column as usize;
                    if other > c && !out[..count].contains(&other) {
                        out[count] = other;
                        count += 1;
                    }
                }
            }
        }
        count
    }
}
