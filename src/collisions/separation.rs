//! The order in which the simplified scheme pushes overlapping pairs apart: row-major
//! order of the lower partner's cell, list order within a cell (one Gauss-Seidel pass,
//! bottom row first).
//!
//! A push reads and writes the two positions of its pair and nothing else, so two pairs
//! without a common particle commute exactly: any order in which every particle sees its
//! pairs in cell order gives bit-identical positions. In a dense bed nearly every pair
//! shares a particle with the one before it in cell order, and each push (a square root
//! and a division) waits for the last. Where the geometry allows it, the pairs are
//! therefore handed out from several *streams* in turn, whose pairs are independent, so
//! that the processor overlaps their pushes:
//!
//! - The columns of cells are split into `S` blocks of at least 4 columns. At diagonal
//!   step `s`, stream `j` holds the pairs of block `j` in row `s - j` (streams to the
//!   right lag one row behind each).
//! - A pair's partners lie in the same or adjacent cells (checked every time; no stream
//!   otherwise). So the pairs of two streams that share a particle can only be the last
//!   two columns of block `j` (row `r`) and the first two of block `j + 1` (row `r - 1`),
//!   which cell order puts first. Each step therefore hands out the streams' pairs
//!   without the last two columns of their blocks, in turn, then those last two columns
//!   (at least 3 columns apart from one stream to the next), in turn.
//! - Steps follow one another, so pairs of different steps keep their cell order.

use crate::particles::CellList;
use std::ops::Range;

/// At most this many streams (more would not fit the processor's window of pushes in
/// flight).
const MAX_STREAMS: usize = 4;
/// Narrowest block of columns: with the last two columns deferred, tails of
/// neighbouring streams stay 3 columns apart.
const MIN_BLOCK: usize = 4;
/// Fewer pairs than one per this many cells are ordered by a comparison sort (the
/// counting sort's sweep over the cells would cost more: a free fall of 45 000 has
/// 38 400 cells and a handful of overlaps).
const SPARSE: usize = 16;

/// Workspaces of the separation order.
#[derive(Debug, Clone, Default)]
pub(crate) struct SeparationOrder {
    /// Cell row and column of each particle slot, `row << 16 | column` (dense
    /// packings only).
    particle_cell: Vec<u32>,
    /// Cell of each pair's lower partner.
    cell: Vec<u32>,
    /// After the sort, where each cell's pairs end in `order`.
    ends: Vec<u32>,
    /// Pair indices, lower partner's row-major cell first, list order within a cell.
    order: Vec<u32>,
    /// How the order is handed out (`None`: as it is).
    streams: Option<Streams>,
}

/// The diagonal streams over the cell grid.
#[derive(Debug, Clone, Copy)]
struct Streams {
    count: usize,
    block: usize,
    columns: usize,
    rows: usize,
}

impl SeparationOrder {
    /// Bytes held (capacity included).
    pub(crate) fn bytes(&self) -> usize {
        4 * (self.particle_cell.capacity()
            + self.cell.capacity()
            + self.ends.capacity()
            + self.order.capacity())
    }

    /// Counting sort of `pairs` by the row-major cell of the lower partner (stable), and
    /// whether streams may hand them out.
    pub(crate) fn sort(&mut self, pairs: &[(u32, u32)], x: &[f64], y: &[f64], cells: &CellList) {
        let lower = |(a, b): (u32, u32)| if y[a as usize] <= y[b as usize] { a } else { b };
        self.cell.clear();
        self.streams = None;
        if 2 * pairs.len() > x.len() && cells.pack_columns_and_rows(x, y, &mut self.particle_cell) {
            // A dense packing: each particle is the lower partner of about two pairs, so
            // its cell is located once.
            if self.cells_of_lower_partners(pairs, y, cells) {
                self.streams = Streams::over(cells);
            }
        } else {
            self.cell.extend(pairs.iter().map(|&pair| {
                let lower = lower(pair) as usize;
                cells.cell_at(x[lower], y[lower])
            }));
        }
        if self.streams.is_some() || SPARSE * self.cell.len() >= cells.cell_count() {
            self.counting_sort(cells.cell_count());
        } else {
            self.comparison_sort();
        }
    }

    /// Fills `cell` from the located particles; returns whether the partners of every
    /// pair are in the same or adjacent cells (rows `0` and `rows - 1` adjacent across a
    /// periodic seam), as the streams assume.
    fn cells_of_lower_partners(
        &mut self,
        pairs: &[(u32, u32)],
        y: &[f64],
        cells: &CellList,
    ) -> bool {
        let n = y.len();
        let (located, y) = (&self.particle_cell[..n], &y[..n]);
        let (columns, seam) = (cells.columns as u32, cells.rows as u32 - 1);
        let mut adjacent = true;
        self.cell.extend(pairs.iter().map(|&(a, b)| {
            let (a, b) = (a as usize, b as usize);
            let (cell_a, cell_b) = (located[a], located[b]);
            let rows_apart = (cell_a >> 16).abs_diff(cell_b >> 16);
            let columns_apart = (cell_a & 0xffff).abs_diff(cell_b & 0xffff);
            adjacent &= (columns_apart <= 1) & ((rows_apart <= 1) | (rows_apart == seam));
            let lower = if y[a] <= y[b] { cell_a } else { cell_b };
            (lower >> 16) * columns + (lower & 0xffff)
        }));
        adjacent
    }

    /// Whether the last sort handed the pairs out from streams.
    #[cfg(test)]
    pub(crate) fn uses_streams(&self) -> bool {
        self.streams.is_some()
    }

    /// [`Self::counting_sort`]'s order for a few pairs among many cells (a dilute gas,
    /// where a counting sort would sweep every cell): by `(cell, index)`, which is the
    /// stable order. The streams, and so `ends`, are not used then.
    fn comparison_sort(&mut self) {
        self.order.clear();
        self.order.extend(0..self.cell.len() as u32);
        let cell = &self.cell;
        self.order.sort_unstable_by_key(|&i| (cell[i as usize], i));
    }

    /// Stable counting sort of the pairs into `order` by `cell`.
    fn counting_sort(&mut self, cell_count: usize) {
        let ends = &mut self.ends;
        ends.clear();
        ends.resize(cell_count + 1, 0);
        for &c in &self.cell {
            ends[c as usize + 1] += 1;
        }
        // Running sum in a register (through memory each cell waits for the last store).
        let mut sum = 0;
        for s in ends.iter_mut() {
            sum += *s;
            *s = sum;
        }
        // Each cell's start advances to its end (the start of the next).
        self.order.clear();
        self.order.resize(self.cell.len(), 0);
        for (i, &c) in self.cell.iter().enumerate() {
            let start = &mut ends[c as usize];
            self.order[*start as usize] = i as u32;
            *start += 1;
        }
    }

    /// Calls `push(batch)` with every pair index once: batches of mutually independent
    /// pairs (up to one per stream), in cell order or interleaved from the streams (the
    /// same result: see the module docs).
    #[inline(always)]
    pub(crate) fn for_each(&self, mut push: impl FnMut(&[usize])) {
        let Some(streams) = self.streams else {
            self.order.iter().for_each(|&i| push(&[i as usize]));
            return;
        };
        let mut ranges: [Range<usize>; MAX_STREAMS] = Default::default();
        for step in 0..streams.rows + streams.count - 1 {
            for tails in [false, true] {
                for (j, range) in ranges[..streams.count].iter_mut().enumerate() {
                    *range = self.stream(streams, step, j, tails);
                }
                self.in_turn(&mut ranges[..streams.count], &mut push);
            }
        }
    }

    /// Positions in `order` of stream `j` at `step`: its block's columns without the
    /// last two, or (`tails`) those two.
    fn stream(&self, streams: Streams, step: usize, j: usize, tails: bool) -> Range<usize> {
        if step < j || step - j >= streams.rows {
            return 0..0;
        }
        let first = j * streams.block;
        let end = if j + 1 == streams.count {
            streams.columns
        } else {
            first + streams.block
        };
        let (from, to) = if tails {
            (end - 2, end)
        } else {
            (first, end - 2)
        };
        let row = (step - j) * streams.columns;
        self.cell_start(row + from)..self.cell_start(row + to)
    }

    /// Where the pairs of cell `c` start in `order` (after the sort).
    #[inline]
    fn cell_start(&self, c: usize) -> usize {
        if c == 0 {
            0
        } else {
            self.ends[c - 1] as usize
        }
    }

    /// Batches of the next pair of each non-empty range until all are empty.
    #[inline(always)]
    fn in_turn(&self, ranges: &mut [Range<usize>], push: &mut impl FnMut(&[usize])) {
        let mut batch = [0usize; MAX_STREAMS];
        loop {
            let mut count = 0;
            for range in ranges.iter_mut() {
                if let Some(k) = range.next() {
                    batch[count] = self.order[k] as usize;
                    count += 1;
                }
            }
            if count == 0 {
                return;
            }
            push(&batch[..count]);
        }
    }
}

impl Streams {
    /// Streams over the cell grid, if it is wide enough for two and tall enough that
    /// no two streams meet across a periodic seam.
    fn over(cells: &CellList) -> Option<Streams> {
        let count = (cells.columns / MIN_BLOCK).min(MAX_STREAMS);
        (count >= 2 && cells.rows >= count + 2).then_some(Streams {
            count,
            block: cells.columns / count,
            columns: cells.columns,
            rows: cells.rows,
        })
    }
}
