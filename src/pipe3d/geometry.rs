//! The 3-D pipe: its cross-section (a square duct or a round pipe of width `W`), its
//! axis `0 <= y < H` (periodic, or closed by a floor and a lid), and where a sphere
//! centre meets a wall (docs/model.md §10).
//!
//! Axes: `y` along the pipe (up in a vertical pipe), `x` and `z` across it, both in
//! `[0, W]`; an inclined pipe turns gravity in the `x`-`y` plane. The round pipe's axis
//! is the line `x = z = W/2`.
//!
//! A sphere of radius `r` stays inside when its centre does: in the duct the centre
//! keeps `r <= x, z <= W - r`; in the round pipe it stays within the cylinder of
//! radius `R = W/2 - r` about the axis. Contact times are exact for straight flight:
//! a plane's is `gap / speed`, the cylinder's the larger root of
//! `|p + v t|^2 = R^2` in the cross-section.

use serde::{Deserialize, Serialize};

use crate::particles::Axial;

/// Shape of the pipe's cross-section.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Shape {
    /// A square duct of side `W`: four flat walls, `x = 0, W` and `z = 0, W`.
    Square,
    /// A round pipe of diameter `W`.
    Round,
}

/// The side walls' ids in [`Pipe3::side_contacts`]: the duct's planes
/// `x = 0, W, z = 0, W` are 0-3, the round pipe's cylinder is 0; the floor and the lid
/// of a closed pipe are [`FLOOR`] and [`LID`].
pub const FLOOR: u32 = 4;
/// The lid of a closed pipe, `y = H`.
pub const LID: u32 = 5;

/// The axial velocity of wall `wall` when the side walls slide at `side` [m/s]: the
/// floor and the lid of a closed pipe stay at rest.
#[inline]
pub fn wall_axial_velocity(wall: u32, side: f64) -> f64 {
    if wall == FLOOR || wall == LID {
        0.0
    } else {
        side
    }
}

/// The longest fall along gravity in a pipe `height` long and `width` across, with
/// `up` the unit vector against gravity in the pipe's axes \[m\]:
/// `|up_y| H + |up_x| W` (`H` in a vertical pipe, `W` across a horizontal one).
pub fn longest_fall(height: f64, width: f64, up: [f64; 3]) -> f64 {
    up[1].abs() * height + up[0].abs() * width
}

/// A pipe of cross-section `shape` and width `W`, `H` long.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pipe3 {
    /// Cross-section.
    pub shape: Shape,
    /// Side of the duct or diameter of the round pipe W \[m\].
    pub width: f64,
    /// Length along the axis H \[m\].
    pub height: f64,
    /// Periodic along `y`, or closed by a floor and a lid.
    pub axial: Axial,
}

impl Pipe3 {
    /// Whether the axis is periodic.
    #[inline]
    pub fn is_periodic(&self) -> bool {
        self.axial == Axial::Periodic
    }

    /// Area of the cross-section [m^2].
    pub fn cross_section(&self) -> f64 {
        match self.shape {
            Shape::Square => self.width * self.width,
            Shape::Round => 0.25 * std::f64::consts::PI * self.width * self.width,
        }
    }

    /// Volume of the pipe [m^3].
    pub fn volume(&self) -> f64 {
        self.cross_section() * self.height
    }

    /// Nearest periodic image of an axial separation `dy` \[m\].
    /// Without branches: pairs across the seam are a random few.
    #[inline]
    pub fn nearest_image(&self, dy: f64) -> f64 {
        let half = 0.5 * self.height;
        let up = if dy < -half { self.height } else { 0.0 };
        let down = if dy > half { self.height } else { 0.0 };
        if self.is_periodic() {
            dy + up - down
        } else {
            dy
        }
    }

    /// `y` wrapped into `[0, H)` in a periodic pipe, unchanged in a closed one.
    #[inline]
    pub fn wrap_y(&self, y: f64) -> f64 {
        if self.is_periodic() {
            crate::periodic::wrap(y, self.height)
        } else {
            y
        }
    }

    /// Whether a sphere of radius `r` centred at `(x, z)` lies within the side walls
    /// (touching allowed, with a tolerance `slack` \[m\] for round-off).
    pub fn holds(&self, r: f64, x: f64, z: f64, slack: f64) -> bool {
        match self.shape {
            Shape::Square => {
                let inside = |s: f64| s >= r - slack && s <= self.width - r + slack;
                inside(x) && inside(z)
            }
            Shape::Round => {
                let (px, pz) = (x - 0.5 * self.width, z - 0.5 * self.width);
                let reach = 0.5 * self.width - r + slack;
                px * px + pz * pz <= reach * reach
            }
        }
    }

    /// Distance \[m\] from a centre at `(x, z)` to the surface where a sphere of radius
    /// `r` touches a side wall (negative beyond it).
    #[inline]
    pub fn side_gap(&self, r: f64, x: f64, z: f64) -> f64 {
        match self.shape {
            Shape::Square => {
                let far = self.width - r;
                (x - r).min(far - x).min(z - r).min(far - z)
            }
            Shape::Round => {
                let c = 0.5 * self.width;
                let (px, pz) = (x - c, z - c);
                (c - r) - (px * px + pz * pz).sqrt()
            }
        }
    }

    /// The centre `(x, z)` of a sphere of radius `r` moved onto the side walls if it lies
    /// beyond them (round-off, an overlap push); unchanged otherwise.
    #[inline]
    pub fn keep_inside(&self, r: f64, x: f64, z: f64) -> (f64, f64) {
        keep_inside(self.shape, self.width, r, x, z)
    }

    /// Earliest contact of a sphere of radius `r` at `(x, z)` moving at `(vx, vz)` with
    /// a side wall within `horizon` \[s\]: `(wall, time)`. A centre already on or
    /// beyond a wall and moving out of the pipe gives time 0. Calls `visit` for every
    /// wall met within the horizon (the duct can meet two planes).
    #[inline]
    pub fn side_contacts(
        &self,
        r: f64,
        (x, z): (f64, f64),
        (vx, vz): (f64, f64),
        horizon: f64,
        mut visit: impl FnMut(u32, f64),
    ) {
        match self.shape {
            Shape::Square => {
                let far = self.width - r;
                if let Some(t) = plane_contact(x - r, -vx, horizon) {
                    visit(0, t);
                }
                if let Some(t) = plane_contact(far - x, vx, horizon) {
                    visit(1, t);
                }
                if let Some(t) = plane_contact(z - r, -vz, horizon) {
                    visit(2, t);
                }
                if let Some(t) = plane_contact(far - z, vz, horizon) {
                    visit(3, t);
                }
            }
            Shape::Round => {
                let c = 0.5 * self.width;
                if let Some(t) = cylinder_contact((x - c, z - c), (vx, vz), c - r, horizon) {
                    visit(0, t);
                }
            }
        }
    }

    /// Inward unit normal `(n_x, n_z)` of side wall `wall` at a sphere centred at
    /// `(x, z)` that touches it.
    #[inline]
    pub fn side_normal(&self, wall: u32, x: f64, z: f64) -> (f64, f64) {
        match self.shape {
            Shape::Square => match wall {
                0 => (1.0, 0.0),
                1 => (-1.0, 0.0),
                2 => (0.0, 1.0),
                _ => (0.0, -1.0),
            },
            Shape::Round => {
                let c = 0.5 * self.width;
                let (px, pz) = (x - c, z - c);
                let length = (px * px + pz * pz).sqrt();
                if length > 0.0 {
                    (-px / length, -pz / length)
                } else {
                    (1.0, 0.0)
                }
            }
        }
    }
}

/// The centre `(x, z)` of a sphere of radius `r` in a pipe of `shape` and width `W`
/// moved onto the side walls if it lies beyond them; unchanged otherwise.
#[inline]
pub fn keep_inside(shape: Shape, width: f64, r: f64, x: f64, z: f64) -> (f64, f64) {
    match shape {
        Shape::Square => {
            let far = (width - r).max(r);
            (x.clamp(r, far), z.clamp(r, far))
        }
        Shape::Round => {
            let c = 0.5 * width;
            let (px, pz) = (x - c, z - c);
            let reach = (c - r).max(0.0);
            let d2 = px * px + pz * pz;
            if d2 <= reach * reach {
                (x, z)
            } else {
                let scale = reach / d2.sqrt();
                (c + px * scale, c + pz * scale)
            }
        }
    }
}

/// Time at which a centre `gap` \[m\] from its contact plane, closing at `closing`
/// [m/s], reaches it, if within `horizon`: `gap / closing`, 0 for a centre already
/// past the plane and still closing.
#[inline]
fn plane_contact(gap: f64, closing: f64, horizon: f64) -> Option<f64> {
    if closing <= 0.0 {
        return None;
    }
    if gap <= 0.0 {
        return Some(0.0);
    }
    (gap <= closing * horizon).then(|| gap / closing)
}

/// Time at which a point at `p` (from the axis, in the cross-section) moving at `v`
/// reaches the circle of radius `reach` from inside, if within `horizon`.
///
/// The larger root of `|v|^2 t^2 + 2 (p.v) t + |p|^2 - R^2 = 0`. With
/// `c = |p|^2 - R^2 < 0` (inside) the roots have opposite signs, and the positive one is
/// `t = (-b + sqrt(b^2 - a c)) / a` (`a = |v|^2`, `b = p.v`), taken as
/// `-c / (b + sqrt(b^2 - a c))` when `b > 0` to avoid cancellation. A point on or
/// beyond the circle and moving out (`b > 0`) meets it at 0.
///
/// ```
/// use plugflow::pipe3d::geometry::cylinder_contact;
/// // From the axis at 2 m/s to a circle of radius 0.01 m: 5 ms.
/// let t = cylinder_contact((0.0, 0.0), (2.0, 0.0), 0.01, 1.0).unwrap();
/// assert!((t - 0.005).abs() < 1e-15);
/// // 3-4-5: from (0.003, 0) at (0, 1) m/s to radius 0.005: z = 0.004 after 4 ms.
/// let t = cylinder_contact((0.003, 0.0), (0.0, 1.0), 0.005, 1.0).unwrap();
/// assert!((t - 0.004).abs() < 1e-15);
/// ```
#[inline]
pub fn cylinder_contact(p: (f64, f64), v: (f64, f64), reach: f64, horizon: f64) -> Option<f64> {
    let a = v.0 * v.0 + v.1 * v.1;
    let b = p.0 * v.0 + p.1 * v.1;
    let c = (p.0 * p.0 + p.1 * p.1) - reach * reach;
    if c >= 0.0 {
        return (b > 0.0).then_some(0.0);
    }
    if c + horizon * (2.0 * b + a * horizon) < 0.0 {
        // Still inside at the horizon: |p + v t|^2 is convex in t, so inside throughout
        // (nearly every sphere in a step: no root taken).
        return None;
    }
    if a == 0.0 {
        return None;
    }
    let root = (b * b - a * c).sqrt();
    let t = if b > 0.0 {
        -c / (b + root)
    } else {
        (root - b) / a
    };
    (t <= horizon).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pipe(shape: Shape) -> Pipe3 {
        Pipe3 {
            shape,
            width: 0.06,
            height: 0.9,
            axial: Axial::Periodic,
        }
    }

    #[test]
    fn a_chord_of_the_cylinder_is_crossed_in_its_length_over_the_speed() {
        // From (x0, 0) along z at speed s: the chord's half-length sqrt(R^2 - x0^2).
        let (reach, speed) = (0.0285, 3.0);
        for x0 in [0.0, 0.01, -0.02, 0.028] {
            let t = cylinder_contact((x0, 0.0), (0.0, speed), reach, 1.0).unwrap();
            let expected = (reach * reach - x0 * x0).sqrt() / speed;
            assert!(
                (t - expected).abs() <= 1e-15 * expected.max(1e-3),
                "{x0}: {t}"
            );
            // Moving back from the far side: the whole chord.
            let p = (x0, -(reach * reach - x0 * x0).sqrt() * (1.0 - 1e-12));
            let t = cylinder_contact(p, (0.0, speed), reach, 1.0).unwrap();
            assert!((t - 2.0 * expected).abs() <= 1e-9 * expected, "{x0}: {t}");
        }
        assert_eq!(cylinder_contact((0.0, 0.0), (1.0, 0.0), 0.01, 0.001), None);
        assert_eq!(
            cylinder_contact((0.011, 0.0), (1.0, 0.0), 0.01, 1.0),
            Some(0.0)
        );
        assert_eq!(cylinder_contact((0.011, 0.0), (-1.0, 0.0), 0.01, 1.0), None);
    }

    #[test]
    fn keep_inside_puts_a_centre_beyond_the_wall_back_on_it() {
        let r = 0.0015;
        for shape in [Shape::Square, Shape::Round] {
            let p = pipe(shape);
            let (x, z) = p.keep_inside(r, 0.07, 0.03);
            assert!(p.holds(r, x, z, 1e-15));
            assert!(!p.holds(r, x + 1e-9, z, 0.0));
            assert_eq!(p.keep_inside(r, 0.03, 0.031), (0.03, 0.031));
        }
    }

    #[test]
    fn the_cylinder_normal_points_to_the_axis() {
        let p = pipe(Shape::Round);
        let (nx, nz) = p.side_normal(0, 0.03 + 0.0285 * 0.6, 0.03 - 0.0285 * 0.8);
        assert!((nx + 0.6).abs() < 1e-12 && (nz - 0.8).abs() < 1e-12);
        assert!((p.cross_section() - 0.25 * std::f64::consts::PI * 0.0036).abs() < 1e-18);
    }
}
