//! The round wall inside the cut cells (docs/model.md §10.4): the arc of the circle in
//! each cross-section cell and the distance from the centroid of the cell's open part
//! to the wall.
//!
//! Offsets are from the pipe's axis, `R = W/2`. The arc of the circle `r = R` inside
//! the rectangle `[x0, x1] x [z0, z1]` is found from the angles where the circle
//! crosses the rectangle's four lines; an interval between two consecutive crossings
//! is inside when its middle is. The centroid of the open part `A` (the disk inside
//! the rectangle) follows from Green's theorem on its boundary, the open parts `l` of
//! the four sides and the arcs `[t1, t2]`:
//!
//! ```text
//!   x_c A = (x1^2 l_east - x0^2 l_west)/2 + (R^3/2) sum [sin t - sin^3 t / 3]_{t1}^{t2}
//!   z_c A = (z1^2 l_north - z0^2 l_south)/2 + (R^3/2) sum [-cos t + cos^3 t / 3]_{t1}^{t2}
//! ```
//!
//! and the wall distance of the cell is `delta = R - |(x_c, z_c)|` (positive: the
//! centroid of a convex part of the disk lies inside it).

use std::f64::consts::PI;

use crate::grid3d::{Grid3, Shape};

/// The wall of each cross-section cell `(i, k)`, index `k * nx + i`.
#[derive(Debug, Clone, PartialEq)]
pub struct RoundWall {
    /// Length of the circle inside the cell, L_w \[m\] (0 away from the wall and in the
    /// square duct).
    pub arc_length: Vec<f64>,
    /// Distance from the centroid of the open part to the wall, delta \[m\] (where
    /// `arc_length > 0`).
    pub wall_distance: Vec<f64>,
}

impl RoundWall {
    /// The arcs and wall distances of `grid`'s cells (none for a square duct).
    pub fn new(grid: &Grid3) -> Self {
        let cells = grid.section_cell_count();
        let mut wall = RoundWall {
            arc_length: vec![0.0; cells],
            wall_distance: vec![0.0; cells],
        };
        if grid.shape != Shape::Round {
            return wall;
        }
        let r = 0.5 * grid.width;
        let x_at = |i: usize| (2 * i as isize - grid.nx as isize) as f64 * (0.5 * grid.dx);
        let z_at = |k: usize| (2 * k as isize - grid.nz as isize) as f64 * (0.5 * grid.dz);
        for k in 0..grid.nz {
            for i in 0..grid.nx {
                let area = grid.open_area_fraction(i, k) * grid.dx * grid.dz;
                if area <= 0.0 {
                    continue;
                }
                let rect = [x_at(i), x_at(i + 1), z_at(k), z_at(k + 1)];
                let sides = [
                    grid.x_face_open_fraction(i, k) * grid.dz,
                    grid.x_face_open_fraction(i + 1, k) * grid.dz,
                    grid.z_face_open_fraction(i, k) * grid.dx,
                    grid.z_face_open_fraction(i, k + 1) * grid.dx,
                ];
                let (length, centroid) = arc_and_centroid(r, rect, sides, area);
                if length > 0.0 {
                    let s = k * grid.nx + i;
                    wall.arc_length[s] = length;
                    wall.wall_distance[s] = (r - centroid[0].hypot(centroid[1])).max(0.0);
                }
            }
        }
        wall
    }
}

/// Arc length of the circle of radius `r` (centre 0) inside `rect = [x0, x1, z0, z1]`,
/// and the centroid of the disk's part inside it, given the open lengths
/// `sides = [west, east, south, north]` and that part's `area`.
pub fn arc_and_centroid(r: f64, rect: [f64; 4], sides: [f64; 4], area: f64) -> (f64, [f64; 2]) {
    let [x0, x1, z0, z1] = rect;
    let mut angles = [0.0f64; 8];
    let mut count = 0;
    for c in [x0, x1] {
        if c.abs() < r {
            let t = (c / r).acos();
            for a in [t, 2.0 * PI - t] {
                angles[count] = a;
                count += 1;
            }
        }
    }
    for c in [z0, z1] {
        if c.abs() < r {
            let t = (c / r).asin();
            for a in [t.rem_euclid(2.0 * PI), PI - t] {
                angles[count] = a;
                count += 1;
            }
        }
    }
    let angles = &mut angles[..count];
    angles.sort_by(f64::total_cmp);
    let inside = |t: f64| {
        let (x, z) = (r * t.cos(), r * t.sin());
        x >= x0 && x <= x1 && z >= z0 && z <= z1
    };
    let (mut length, mut moment_x, mut moment_z) = (0.0, 0.0, 0.0);
    let primitive_x = |t: f64| t.sin() - t.sin().powi(3) / 3.0;
    let primitive_z = |t: f64| -t.cos() + t.cos().powi(3) / 3.0;
    let mut add_arc = |t1: f64, t2: f64| {
        length += r * (t2 - t1);
        moment_x += primitive_x(t2) - primitive_x(t1);
        moment_z += primitive_z(t2) - primitive_z(t1);
    };
    if angles.is_empty() {
        if inside(0.0) {
            add_arc(0.0, 2.0 * PI);
        }
    } else {
        for n in 0..angles.len() {
            let t1 = angles[n];
            let t2 = if n + 1 < angles.len() {
                angles[n + 1]
            } else {
                angles[0] + 2.0 * PI
            };
            if t2 > t1 && inside(0.5 * (t1 + t2)) {
                add_arc(t1, t2);
            }
        }
    }
    let [west, east, south, north] = sides;
    let r3 = 0.5 * r * r * r;
    let x_c = (0.5 * (x1 * x1 * east - x0 * x0 * west) + r3 * moment_x) / area;
    let z_c = (0.5 * (z1 * z1 * north - z0 * z0 * south) + r3 * moment_z) / area;
    (length, [x_c, z_c])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quarter_disk_has_its_centroid_and_arc() {
        // The quarter x, z in [0, R]: arc pi R / 2, centroid (4R/(3 pi), 4R/(3 pi)).
        let r = 0.03;
        let area = 0.25 * PI * r * r;
        let (length, c) = arc_and_centroid(r, [0.0, r, 0.0, r], [r, 0.0, r, 0.0], area);
        assert!((length - 0.5 * PI * r).abs() < 1e-15);
        let exact = 4.0 * r / (3.0 * PI);
        assert!((c[0] - exact).abs() < 1e-15 && (c[1] - exact).abs() < 1e-15);
    }

    #[test]
    fn arcs_sum_to_the_circumference_and_distances_are_positive() {
        for n in [1, 2, 5, 10, 40, 41] {
            let g = Grid3::new(n, n, 3, 0.06, 0.1, Shape::Round).unwrap();
            let wall = RoundWall::new(&g);
            let total: f64 = wall.arc_length.iter().sum();
            assert!((total - PI * 0.06).abs() < 1e-12, "{n}: {total}");
            for s in 0..n * n {
                if wall.arc_length[s] > 0.0 {
                    let d = wall.wall_distance[s];
                    assert!(d > 0.0 && d <= 0.03, "{n} cell {s}: {d}");
                }
            }
        }
        // One cell holding the whole circle: centroid at the axis.
        let g = Grid3::new(1, 1, 3, 0.06, 0.1, Shape::Round).unwrap();
        assert!((RoundWall::new(&g).wall_distance[0] - 0.03).abs() < 1e-15);
    }
}
