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
use crate::parallel::Threads;

/// Spheres a task of the list's build takes, about (whole cells).
const GROUP: usize = 8192;

/// Slots a task of the list's sort and copies takes.
const BLOCK: usize = 4096;

/// The pairs within reach, and the positions they were found at.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NeighbourList {
    /// The pairs, `pairs[..pair_count]`; the buffer only grows (no zeroing per build).
    pairs: Vec<(u32, u32)>,
    pair_count: usize,
    /// Positions at the build.
    built_at: [Vec<f64>; 3],
    /// Cells across (x, z) and along (y); cell sizes.
    cells: [usize; 3],
    size: [f64; 3],
    /// `start[c]..start[c + 1]` indexes `members` for cell `c`.
    start: Vec<u32>,
    members: Vec<u32>,
    cell_of: Vec<u32>,
    /// Positions in the order of `members`.
    sorted: Vec<[f64; 3]>,
    skin: f64,
    valid: bool,
    /// Largest `|displacement - common_shift|` since the build \[m\].
    largest_displacement: f64,
    /// The common displacement `u` since the build \[m\].
    common_shift: [f64; 3],
    /// Spheres within `skin` of a wall at the build.
    near_walls: Vec<u32>,
}

impl NeighbourList {
    /// The pairs found at the last build.
    #[inline]
    pub fn pairs(&self) -> &[(u32, u32)] {
        &self.pairs[..self.pair_count]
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
    /// relative closing, `2 max|displacement - u| + reach <= skin` (the displacements
    /// since the build as last reported by [`Self::track`]), and its spheres near the
    /// walls every sphere that can reach a wall within `wall_reach` \[m\]: one that was
    /// `skin` or more from every wall has moved at most `max|displacement - u| + |u|`
    /// (`u` across the pipe only when it is periodic).
    pub fn holds(&self, pipe: &Pipe3, count: usize, reach: f64, wall_reach: f64) -> bool {
        let u = self.common_shift;
        let common = if pipe.is_periodic() {
            u[0].hypot(u[2])
        } else {
            (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt()
        };
        let largest = self.largest_displacement;
        self.valid
            && self.built_at[0].len() == count
            && 2.0 * largest + reach <= self.skin
            && largest + common + wall_reach <= self.skin
    }

    /// The spheres that were within `skin` of a wall at the build, in slot order.
    #[inline]
    pub fn near_walls(&self) -> &[u32] {
        &self.near_walls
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

    /// Counts a move of up to `distance` \[m\] of some spheres since the last
    /// [`Self::track`] (a position correction) in the largest displacement.
    pub fn widen(&mut self, distance: f64) {
        self.largest_displacement += distance;
    }

    /// Rebuilds the list of pairs closer than `diameter + skin` \[m\].
    pub fn build(&mut self, pipe: &Pipe3, s: &Spheres, diameter: f64, skin: f64) {
        self.sort(&Threads::One, pipe, s, diameter, skin);
        self.find_pairs(&Threads::One, pipe, s, diameter, skin);
    }

    /// [`Self::build`] for spheres just put in the order [`Self::spatial_order`] gave
    /// (with the same `diameter` and `skin`): the cells are those of that sort, each
    /// slot now its own member. The pairs are found cell group by cell group on
    /// `threads` (the same list on any count).
    pub fn build_reordered(
        &mut self,
        threads: &Threads,
        pipe: &Pipe3,
        s: &Spheres,
        diameter: f64,
        skin: f64,
    ) {
        assert_eq!(
            self.members.len(),
            s.len(),
            "reordered by this list's order"
        );
        for (m, member) in self.members.iter_mut().enumerate() {
            *member = m as u32;
        }
        self.find_pairs(threads, pipe, s, diameter, skin);
    }

    /// The pairs from the cells of the last sort, group by group of cells holding
    /// about [`GROUP`] members (fixed by the cells, not by the thread count), side by
    /// side on `threads`, joined in cell order.
    fn find_pairs(
        &mut self,
        threads: &Threads,
        pipe: &Pipe3,
        s: &Spheres,
        diameter: f64,
        skin: f64,
    ) {
        let range = diameter + skin;
        let reach2 = range * range;
        // The positions in cell order: each cell's members are then contiguous.
        self.sorted.resize(s.len(), [0.0; 3]);
        let tasks: Vec<_> = (self.sorted.chunks_mut(BLOCK))
            .zip(self.members.chunks(BLOCK))
            .collect();
        threads.for_each(tasks, |(sorted, members)| {
            for (p, &k) in sorted.iter_mut().zip(members) {
                let k = k as usize;
                *p = [s.x[k], s.y[k], s.z[k]];
            }
        });
        let cells = self.cell_count();
        if threads.is_one() {
            // One group, found straight into the list's own buffer.
            let mut pairs = std::mem::take(&mut self.pairs);
            self.pair_count = self.pairs_of_cells(pipe, 0..cells, reach2, &mut pairs);
            self.pairs = pairs;
            self.finish_build(threads, pipe, s, diameter);
            return;
        }
        let groups = s.len().div_ceil(GROUP);
        let first_cell = |g: usize| {
            let member = (g * GROUP) as u32;
            self.start[..cells].partition_point(|&start| start < member)
        };
        let tasks: Vec<std::ops::Range<usize>> = (0..groups)
            .map(|g| {
                first_cell(g)..if g + 1 == groups {
                    cells
                } else {
                    first_cell(g + 1)
                }
            })
            .collect();
        let list = &*self;
        let mut found = Vec::new();
        let group = |cells| {
            let mut pairs = Vec::new();
            let count = list.pairs_of_cells(pipe, cells, reach2, &mut pairs);
            pairs.truncate(count);
            pairs
        };
        threads.map_in_order(tasks, group, &mut found);
        self.pair_count = found.iter().map(Vec::len).sum();
        if self.pairs.len() < self.pair_count {
            self.pairs.resize(self.pair_count, (0, 0));
        }
        let mut rest = &mut self.pairs[..self.pair_count];
        let mut copies = Vec::with_capacity(found.len());
        for part in &found {
            let (to, after) = std::mem::take(&mut rest).split_at_mut(part.len());
            copies.push((to, &part[..]));
            rest = after;
        }
        threads.for_each(copies, |(to, part)| to.copy_from_slice(part));
        self.finish_build(threads, pipe, s, diameter);
    }

    /// After the pairs: the build's positions, the spheres near a wall, the tracking.
    fn finish_build(&mut self, threads: &Threads, pipe: &Pipe3, s: &Spheres, diameter: f64) {
        let copies: Vec<_> = self.built_at.iter_mut().zip([&s.x, &s.y, &s.z]).collect();
        threads.for_each(copies, |(axis, v)| {
            axis.clear();
            axis.extend_from_slice(v);
        });
        self.find_near_walls(threads, pipe, s, 0.5 * diameter);
        self.valid = true;
        self.largest_displacement = 0.0;
        self.common_shift = [0.0; 3];
    }

    /// The pairs of the cells in `cells` with their forward neighbours closer than
    /// `sqrt(reach2)`, in cell order, into `pairs[..count]`; returns the count (the
    /// buffer only grows: room is made for every pair tested, written without a branch).
    fn pairs_of_cells(
        &self,
        pipe: &Pipe3,
        cells: std::ops::Range<usize>,
        reach2: f64,
        pairs: &mut Vec<(u32, u32)>,
    ) -> usize {
        let (members, sorted) = (&self.members, &self.sorted);
        let close = |ma: usize, mb: usize| {
            let (a, b) = (&sorted[ma], &sorted[mb]);
            let dx = a[0] - b[0];
            let dy = pipe.nearest_image(a[1] - b[1]);
            let dz = a[2] - b[2];
            dx * dx + dy * dy + dz * dz < reach2
        };
        let mut found = 0;
        let mut ranges: [std::ops::Range<usize>; 27] = std::array::from_fn(|_| 0..0);
        for c in cells {
            let own = self.span(c);
            if own.is_empty() {
                continue; // most of a long pipe's cells
            }
            // Member ranges of the forward neighbours; the first continues the cell's own.
            let (tail_end, count) = self.forward_ranges(pipe, c, &mut ranges);
            // Written without a branch (one pair in seven is close: a coin the branch
            // predictor cannot learn), into room made for every pair tested.
            let tested: usize =
                ranges[..count].iter().map(|r| r.len()).sum::<usize>() + tail_end - own.start;
            let needed = found + own.len() * tested;
            if pairs.len() < needed {
                pairs.resize(needed.max(2 * pairs.len()), (0, 0));
            }
            for ma in own.clone() {
                let a = members[ma];
                for mb in (ma + 1..tail_end).chain(ranges[..count].iter().flat_map(|r| r.clone())) {
                    pairs[found] = (a, members[mb]);
                    found += close(ma, mb) as usize;
                }
            }
        }
        found
    }

    /// The spheres whose centre is within `skin` of its contact surface with a wall
    /// (the side walls; the floor and the lid of a closed pipe).
    fn find_near_walls(&mut self, threads: &Threads, pipe: &Pipe3, s: &Spheres, r: f64) {
        let skin = self.skin;
        let near = |k: &usize| {
            let k = *k;
            let mut gap = pipe.side_gap(r, s.x[k], s.z[k]);
            if !pipe.is_periodic() {
                gap = gap.min(s.y[k] - r).min(pipe.height - r - s.y[k]);
            }
            gap < skin
        };
        self.near_walls.clear();
        if threads.is_one() {
            (self.near_walls).extend((0..s.len()).filter(near).map(|k| k as u32));
            return;
        }
        let blocks: Vec<usize> = (0..s.len().div_ceil(BLOCK)).collect();
        let block = |b: usize| -> Vec<u32> {
            let slots = b * BLOCK..((b + 1) * BLOCK).min(s.len());
            slots.filter(near).map(|k| k as u32).collect()
        };
        let mut found = Vec::new();
        threads.map_in_order(blocks, block, &mut found);
        for part in &found {
            self.near_walls.extend_from_slice(part);
        }
    }

    /// The slots in the order of the cells a build with `diameter` and `skin` \[m\]
    /// would use (axial layer by layer, ascending slots within a cell): storing the
    /// spheres in this order keeps neighbours close in memory.
    pub fn spatial_order(
        &mut self,
        threads: &Threads,
        pipe: &Pipe3,
        s: &Spheres,
        diameter: f64,
        skin: f64,
    ) -> &[u32] {
        self.sort(threads, pipe, s, diameter, skin);
        self.valid = false;
        &self.members
    }

    /// Cells of at least `diameter + skin`, and the slots sorted into them.
    fn sort(&mut self, threads: &Threads, pipe: &Pipe3, s: &Spheres, diameter: f64, skin: f64) {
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
        self.sort_into_cells(threads, s);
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
            + self.sorted.capacity() * 24
            + self.near_walls.capacity() * 4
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
    fn sort_into_cells(&mut self, threads: &Threads, s: &Spheres) {
        let n = s.len();
        let mut cell_of = std::mem::take(&mut self.cell_of);
        cell_of.resize(n, 0);
        let list = &*self;
        let tasks: Vec<(usize, &mut [u32])> = (cell_of.chunks_mut(BLOCK).enumerate())
            .map(|(b, cells)| (b * BLOCK, cells))
            .collect();
        threads.for_each(tasks, |(first, cells)| {
            for (c, k) in cells.iter_mut().zip(first..) {
                *c = list.locate(s.x[k], s.y[k], s.z[k]) as u32;
            }
        });
        self.cell_of = cell_of;
        let cells = self.cell_count();
        crate::periodic::sort_by_cell(&self.cell_of, cells, &mut self.start, &mut self.members);
    }

    /// The members of cell `c`'s forward neighbours ([`Self::forward_neighbours`]) as
    /// ranges of `members`: cells next to each other in a row of the cross-section are
    /// contiguous there, so the 13 cells are at most 7 ranges and the first, the next
    /// cell of the row, continues the cell's own members. Returns the end of that
    /// continued range and the number of other ranges written to `out`.
    fn forward_ranges(
        &self,
        pipe: &Pipe3,
        c: usize,
        out: &mut [std::ops::Range<usize>; 27],
    ) -> (usize, usize) {
        let [nx, ny, nz] = self.cells;
        if ny < 3 {
            let mut cells = [0usize; 27];
            let count = self.forward_neighbours(pipe, c, &mut cells);
            for (range, &other) in out.iter_mut().zip(&cells[..count]) {
                *range = self.span(other);
            }
            return (self.span(c).end, count);
        }
        let (i, k, j) = (c % nx, (c / nx) % nz, c / (nx * nz));
        let start = |cell: usize| self.start[cell] as usize;
        // Columns i-1..=i+1 of row (layer, k') clipped to the section, as one range.
        let row = |layer: usize, row_k: usize| {
            let base = (layer * nz + row_k) * nx;
            start(base + i.saturating_sub(1))..start(base + (i + 1).min(nx - 1) + 1)
        };
        let tail_end = start(c + if i + 1 < nx { 2 } else { 1 });
        let mut count = 0;
        if k + 1 < nz {
            out[count] = row(j, k + 1);
            count += 1;
        }
        let above = (j + 1 < ny).then_some(j + 1);
        let below = (j == 0 && pipe.is_periodic()).then_some(ny - 1);
        for layer in above.into_iter().chain(below) {
            for row_k in k.saturating_sub(1)..=(k + 1).min(nz - 1) {
                out[count] = row(layer, row_k);
                count += 1;
            }
        }
        (tail_end, count)
    }

    /// The distinct cells adjacent to `c` (26-neighbourhood, the axis periodic) with a
    /// larger index, so each pair of cells is visited once: of the 13 forward offsets
    /// (the layer above, the row ahead in this layer, the next cell in this row), those
    /// inside the cross-section; across the periodic seam the layer above layer
    /// `ny - 1` is layer 0, whose index is smaller, and that pair is visited from
    /// layer 0 through its layer below. With fewer than three layers the general rule
    /// (every neighbour with a larger index, once) is used.
    fn forward_neighbours(&self, pipe: &Pipe3, c: usize, out: &mut [usize; 27]) -> usize {
        let [nx, ny, nz] = self.cells;
        let (i, k, j) = (c % nx, (c / nx) % nz, c / (nx * nz));
        if ny < 3 {
            return self.forward_neighbours_of_a_short_pipe(pipe, (i, k, j), out);
        }
        let column = |di: isize| (i as isize + di) as usize;
        let in_section = |di: isize, dk: isize| {
            (0..nx as isize).contains(&(i as isize + di))
                && (0..nz as isize).contains(&(k as isize + dk))
        };
        let index = |row: usize, dk: isize, di: isize| {
            (row * nz + (k as isize + dk) as usize) * nx + column(di)
        };
        let mut count = 0;
        let mut add = |other: usize| {
            out[count] = other;
            count += 1;
        };
        if in_section(1, 0) {
            add(c + 1);
        }
        for di in [-1, 0, 1] {
            if in_section(di, 1) {
                add(index(j, 1, di));
            }
        }
        let above = (j + 1 < ny).then_some(j + 1);
        let below = (j == 0 && pipe.is_periodic()).then_some(ny - 1);
        for row in above.into_iter().chain(below) {
            for dk in [-1, 0, 1] {
                for di in [-1, 0, 1] {
                    if in_section(di, dk) {
                        add(index(row, dk, di));
                    }
                }
            }
        }
        count
    }

    /// [`Self::forward_neighbours`] for a pipe of one or two layers, where the layers
    /// above and below can be one.
    fn forward_neighbours_of_a_short_pipe(
        &self,
        pipe: &Pipe3,
        (i, k, j): (usize, usize, usize),
        out: &mut [usize; 27],
    ) -> usize {
        let [nx, ny, nz] = self.cells;
        let c = (j * nz + k) * nx + i;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::{Axial, Random};
    use crate::pipe3d::Shape;

    /// Random centres inside `pipe` (overlaps allowed: the list does not care).
    fn scattered(pipe: &Pipe3, count: usize, r: f64, seed: u64) -> Spheres {
        let mut random = Random::new(seed);
        let mut s = Spheres::with_capacity(count);
        while s.len() < count {
            let (x, z) = (
                random.uniform(r, pipe.width - r),
                random.uniform(r, pipe.width - r),
            );
            if pipe.holds(r, x, z, 0.0) {
                s.push(x, random.uniform(0.0, pipe.height), z);
            }
        }
        s
    }

    #[test]
    fn the_list_holds_exactly_the_pairs_a_search_over_all_pairs_finds() {
        let (d, skin) = (0.003, 0.0009);
        // Tall and short (one, two, three layers of cells), periodic and closed.
        for (height, axial) in [
            (0.1, Axial::Periodic),
            (0.1, Axial::Closed),
            (0.004, Axial::Periodic),
            (0.008, Axial::Periodic),
            (0.012, Axial::Periodic),
        ] {
            for shape in [Shape::Square, Shape::Round] {
                let pipe = Pipe3 {
                    shape,
                    width: 0.03,
                    height,
                    axial,
                };
                let s = scattered(&pipe, 1500.min((height * 20_000.0) as usize), 0.5 * d, 5);
                let mut list = NeighbourList::default();
                list.build(&pipe, &s, d, skin);
                let mut found: Vec<(u32, u32)> = list
                    .pairs()
                    .iter()
                    .map(|&(a, b)| (a.min(b), a.max(b)))
                    .collect();
                found.sort_unstable();
                let mut expected = Vec::new();
                for a in 0..s.len() {
                    for b in a + 1..s.len() {
                        let dx = s.x[a] - s.x[b];
                        let dy = pipe.nearest_image(s.y[a] - s.y[b]);
                        let dz = s.z[a] - s.z[b];
                        if dx * dx + dy * dy + dz * dz < (d + skin).powi(2) {
                            expected.push((a as u32, b as u32));
                        }
                    }
                }
                assert!(!expected.is_empty());
                assert_eq!(found, expected, "{shape:?}, H = {height}, {axial:?}");
            }
        }
    }
}
