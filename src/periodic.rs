//! The periodic axis, shared by the slice and the 3-D pipe: positions wrapped into
//! `[0, H)` and rows that wrap around.

/// `y` wrapped into `[0, length)`; a position already inside is returned as it is (no
/// division). `rem_euclid` can round a tiny negative `y` up to `length` itself, which
/// is taken as 0.
#[inline]
pub fn wrap(y: f64, length: f64) -> f64 {
    if (0.0..length).contains(&y) {
        return y;
    }
    let w = y.rem_euclid(length);
    if w >= length {
        0.0
    } else {
        w
    }
}

/// The row after `j` of `count`, periodic.
#[inline]
pub fn next(j: usize, count: usize) -> usize {
    if j + 1 == count {
        0
    } else {
        j + 1
    }
}

/// The row before `j` of `count`, periodic.
#[inline]
pub fn previous(j: usize, count: usize) -> usize {
    if j == 0 {
        count - 1
    } else {
        j - 1
    }
}

/// Counting sort of slots by cell: `cell_of[k]` is slot `k`'s cell; fills `start`
/// (`start[c]..start[c + 1]` indexes `members` for cell `c`, one entry more than
/// `cells`) and `members` (slots ascending within a cell). No allocation once sized.
pub fn sort_by_cell(cell_of: &[u32], cells: usize, start: &mut Vec<u32>, members: &mut Vec<u32>) {
    let n = cell_of.len();
    start.clear();
    start.resize(cells + 1, 0);
    members.resize(n, 0);
    for &c in cell_of {
        start[c as usize + 1] += 1;
    }
    for c in 1..start.len() {
        start[c] += start[c - 1];
    }
    // Fill from the back, so that slots stay ascending within a cell; each start[c + 1]
    // ends at the beginning of cell c, then shifts back.
    for k in (0..n).rev() {
        let c = cell_of[k] as usize + 1;
        start[c] -= 1;
        members[start[c] as usize] = k as u32;
    }
    start.copy_within(1..=cells, 0);
    start[cells] = n as u32;
}
