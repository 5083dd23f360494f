//! Struct-of-arrays storage of spheres in 3-D, and the starts that fill a pipe.

use crate::parallel::Threads;
use serde::{Deserialize, Serialize};

use super::geometry::Pipe3;
use super::region::Region;
use crate::particles::Random;
use crate::particles::NEVER_COLLIDED;

/// All spheres, one array per component; slot `k` of every array is sphere `k`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Spheres {
    /// Position across the pipe x \[m\], `0 <= x <= W` (gravity's cross direction).
    pub x: Vec<f64>,
    /// Axial position y \[m\], `0 <= y < H`.
    pub y: Vec<f64>,
    /// Position across the pipe z \[m\], `0 <= z <= W`.
    pub z: Vec<f64>,
    /// Velocity v_x [m/s].
    pub vx: Vec<f64>,
    /// Velocity v_y [m/s].
    pub vy: Vec<f64>,
    /// Velocity v_z [m/s].
    pub vz: Vec<f64>,
    /// Angular velocity omega_x [rad/s].
    pub wx: Vec<f64>,
    /// Angular velocity omega_y [rad/s].
    pub wy: Vec<f64>,
    /// Angular velocity omega_z [rad/s].
    pub wz: Vec<f64>,
    /// Time of the sphere's last collision t_last \[s\] (TC model).
    pub last_collision: Vec<f64>,
    /// Permanent id (the order of creation); slots are reordered in space.
    pub id: Vec<u32>,
}

impl Spheres {
    /// Empty storage with room for `count` spheres.
    pub fn with_capacity(count: usize) -> Self {
        let v = || Vec::with_capacity(count);
        Spheres {
            x: v(),
            y: v(),
            z: v(),
            vx: v(),
            vy: v(),
            vz: v(),
            wx: v(),
            wy: v(),
            wz: v(),
            last_collision: v(),
            id: Vec::with_capacity(count),
        }
    }

    /// Number of spheres.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Adds a sphere at rest, not spinning, at `(x, y, z)`.
    pub fn push(&mut self, x: f64, y: f64, z: f64) {
        self.x.push(x);
        self.y.push(y);
        self.z.push(z);
        for v in [
            &mut self.vx,
            &mut self.vy,
            &mut self.vz,
            &mut self.wx,
            &mut self.wy,
            &mut self.wz,
        ] {
            v.push(0.0);
        }
        self.last_collision.push(NEVER_COLLIDED);
        self.id.push(self.id.len() as u32);
    }

    /// Reorders the slots: new slot `m` takes old slot `order[m]` (a permutation of
    /// `0..len`), through the workspace `scratch`.
    pub fn permute(&mut self, order: &[u32], scratch: &mut Vec<f64>) {
        self.permute_on(&Threads::One, order, std::slice::from_mut(scratch));
    }

    /// [`Self::permute`] array by array side by side on `threads`, with one scratch
    /// vector each of `scratch` (the arrays take turns on fewer; at least one).
    pub fn permute_on(&mut self, threads: &Threads, order: &[u32], scratch: &mut [Vec<f64>]) {
        assert_eq!(order.len(), self.len(), "one entry per sphere");
        assert!(!scratch.is_empty(), "a scratch vector");
        let arrays = [
            &mut self.x,
            &mut self.y,
            &mut self.z,
            &mut self.vx,
            &mut self.vy,
            &mut self.vz,
            &mut self.wx,
            &mut self.wy,
            &mut self.wz,
            &mut self.last_collision,
        ];
        let width = scratch.len();
        let mut arrays = arrays.into_iter();
        loop {
            let tasks: Vec<_> = arrays
                .by_ref()
                .take(width)
                .zip(scratch.iter_mut())
                .collect();
            if tasks.is_empty() {
                break;
            }
            threads.for_each(tasks, |(v, scratch)| {
                scratch.clear();
                scratch.extend(order.iter().map(|&k| v[k as usize]));
                std::mem::swap(v, scratch);
            });
        }
        let id: Vec<u32> = order.iter().map(|&k| self.id[k as usize]).collect();
        self.id = id;
    }

    /// Slot of each id: `slots[id] = k` (ids are `0..len`).
    pub fn slots_by_id(&self) -> Vec<usize> {
        let mut slots = vec![0; self.len()];
        for (k, &id) in self.id.iter().enumerate() {
            slots[id as usize] = k;
        }
        slots
    }

    /// Position of sphere `k`.
    #[inline]
    pub fn position(&self, k: usize) -> [f64; 3] {
        [self.x[k], self.y[k], self.z[k]]
    }

    /// Velocity of sphere `k`.
    #[inline]
    pub fn velocity(&self, k: usize) -> [f64; 3] {
        [self.vx[k], self.vy[k], self.vz[k]]
    }

    /// Angular velocity of sphere `k`.
    #[inline]
    pub fn spin(&self, k: usize) -> [f64; 3] {
        [self.wx[k], self.wy[k], self.wz[k]]
    }

    /// Total momentum per unit particle mass, `sum v_k` [m/s].
    pub fn momentum(&self) -> [f64; 3] {
        let sum = |v: &[f64]| v.iter().sum::<f64>();
        [sum(&self.vx), sum(&self.vy), sum(&self.vz)]
    }

    /// Translational and rotational kinetic energy per unit particle mass,
    /// `sum (|v|^2 + (I/m) |omega|^2) / 2` [m^2/s^2], with `I/m = (2/5) r^2`.
    pub fn kinetic_energy(&self, radius: f64) -> (f64, f64) {
        let inertia = crate::particles::INERTIA_FACTOR * radius * radius;
        let mut translation = 0.0;
        let mut rotation = 0.0;
        for k in 0..self.len() {
            let (v, w) = (self.velocity(k), self.spin(k));
            translation += 0.5 * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            rotation += 0.5 * inertia * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
        }
        (translation, rotation)
    }

    /// Velocity components drawn uniformly in `[-speed, speed]`, in slot order (x, y, z
    /// for each sphere).
    pub fn give_uniform_velocities(&mut self, speed: f64, random: &mut Random) {
        for k in 0..self.len() {
            self.vx[k] = random.uniform(-speed, speed);
            self.vy[k] = random.uniform(-speed, speed);
            self.vz[k] = random.uniform(-speed, speed);
        }
    }
}

/// Spheres on a simple cubic lattice of spacing `a` \[m\], at `((i + 1/2) a, (j + 1/2) a,
/// (k + 1/2) a)` measured from the lower corner of the cross-section and the bottom,
/// wherever the centre lies within `reach` \[m\] of the axis (round) or of the duct's
/// walls by `W/2 - reach` (square), up to `top` \[m\], axial layer by layer (at most
/// `count` spheres). This is the start of the LIGGGHTS pipe benchmark.
pub fn lattice(pipe: &Pipe3, spacing: f64, reach: f64, top: f64, count: usize) -> Spheres {
    let c = 0.5 * pipe.width;
    let across = (pipe.width / spacing).floor() as usize;
    let layer = (across * across).min(count);
    let mut spheres = Spheres::with_capacity(layer);
    let mut j = 0;
    while spheres.len() < count {
        let y = (j as f64 + 0.5) * spacing;
        if y > top || y >= pipe.height {
            break;
        }
        for k in 0..across {
            for i in 0..across {
                let (x, z) = ((i as f64 + 0.5) * spacing, (k as f64 + 0.5) * spacing);
                let inside = match pipe.shape {
                    super::Shape::Round => (x - c).powi(2) + (z - c).powi(2) <= reach * reach,
                    super::Shape::Square => (x - c).abs() <= reach && (z - c).abs() <= reach,
                };
                if inside && spheres.len() < count {
                    spheres.push(x, y, z);
                }
            }
        }
        j += 1;
    }
    spheres
}

/// Spacing factor of the close packing: its spheres `1e-9 d_p` apart rather than
/// touching, so that round-off makes no overlaps to push apart at the start.
const CLOSE_PACKING_GAP: f64 = 1.0 + 1e-9;

/// The sites of a face-centred cubic packing of spheres of diameter `diameter` \[m\] in
/// `pipe`, from the bottom up, in the order they fill: `(a/2) (i, j, k)` with
/// `i + j + k` even and `a = sqrt(2) d`, centred on the pipe's axis across and from
/// `y = r` along it, every centre within the walls; layers stop `d` short of the top,
/// so that a periodic pipe's top layer clears the bottom one's image. Calls
/// `site(x, y, z)` until it returns false.
fn close_packed_sites(pipe: &Pipe3, diameter: f64, mut site: impl FnMut(f64, f64, f64) -> bool) {
    let r = 0.5 * diameter;
    let half = 0.5 * std::f64::consts::SQRT_2 * diameter * CLOSE_PACKING_GAP;
    let c = 0.5 * pipe.width;
    let across = (c / half).floor() as i64 + 1;
    let mut j = 0i64;
    loop {
        let y = r + half * j as f64;
        // The top layer `d` below the top: clear of the bottom layer's image.
        if y > pipe.height - diameter {
            return;
        }
        for k in -across..=across {
            for i in -across..=across {
                if (i + j + k).rem_euclid(2) != 0 {
                    continue;
                }
                let (x, z) = (c + half * i as f64, c + half * k as f64);
                if pipe.holds(r, x, z, 0.0) && !site(x, y, z) {
                    return;
                }
            }
        }
        j += 1;
    }
}

/// `count` spheres at rest in a close packing from the bottom of `pipe`
/// (face-centred cubic, from the bottom, every centre within the walls); `None` if
/// fewer fit ([`close_packed_capacity`]).
pub fn close_packed(pipe: &Pipe3, diameter: f64, count: usize) -> Option<Spheres> {
    let mut spheres = Spheres::with_capacity(count);
    close_packed_sites(pipe, diameter, |x, y, z| {
        if spheres.len() < count {
            spheres.push(x, y, z);
        }
        spheres.len() < count
    });
    (spheres.len() == count).then_some(spheres)
}

/// How many spheres the close packing of [`close_packed`] holds in `pipe`.
pub fn close_packed_capacity(pipe: &Pipe3, diameter: f64) -> usize {
    let mut count = 0;
    close_packed_sites(pipe, diameter, |_, _, _| {
        count += 1;
        true
    });
    count
}

/// Largest solids fraction of the pipe's volume that [`random`] is asked to reach
/// (random sequential addition jams near 0.38 in 3-D and slows well before).
pub const RANDOM_VOLUME_FRACTION: f64 = 0.3;

/// `count` spheres of `diameter` placed one by one at uniformly random centres in the
/// pipe (inside its walls by a radius; along a periodic axis anywhere), each kept only
/// if it overlaps none placed before (random sequential addition), at rest. `None` if
/// the spheres do not all find room within 1000 tries each on average. The same
/// generator state gives the same spheres.
pub fn random(pipe: &Pipe3, diameter: f64, count: usize, random: &mut Random) -> Option<Spheres> {
    random_in(pipe, &Region::default(), diameter, count, random)
}

/// [`random`] with the centres drawn in `region` only.
pub fn random_in(
    pipe: &Pipe3,
    region: &Region,
    diameter: f64,
    count: usize,
    random: &mut Random,
) -> Option<Spheres> {
    let r = 0.5 * diameter;
    let (low, high) = (r, pipe.width - r);
    let (bottom, top) = if pipe.is_periodic() {
        (0.0, pipe.height)
    } else {
        (r, pipe.height - r)
    };
    // Cells of at least d along each axis; a candidate meets only the 27 around it.
    let across = ((pipe.width / diameter).floor() as usize).max(1);
    let along = ((pipe.height / diameter).floor() as usize).max(1);
    let cell = |v: f64, length: f64, n: usize| ((v / length * n as f64) as usize).min(n - 1);
    let mut cells: Vec<Vec<u32>> = vec![Vec::new(); across * across * along];
    let mut spheres = Spheres::with_capacity(count);
    let mut tries = 0usize;
    while spheres.len() < count {
        tries += 1;
        if tries > 1000 * count.max(1) {
            return None;
        }
        let (x, z) = (random.uniform(low, high), random.uniform(low, high));
        let y = random.uniform(bottom, top);
        if !pipe.holds(r, x, z, 0.0) || !region.contains([x, y, z]) {
            continue;
        }
        let (i, k, j) = (
            cell(x, pipe.width, across),
            cell(z, pipe.width, across),
            cell(y, pipe.height, along),
        );
        let clear = neighbour_cells(i, k, j, across, along, pipe.is_periodic()).all(|c| {
            cells[c].iter().all(|&m| {
                let m = m as usize;
                let dy = pipe.nearest_image(y - spheres.y[m]);
                let (dx, dz) = (x - spheres.x[m], z - spheres.z[m]);
                dx * dx + dy * dy + dz * dz >= diameter * diameter
            })
        });
        if clear {
            cells[(j * across + k) * across + i].push(spheres.len() as u32);
            spheres.push(x, y, z);
        }
    }
    Some(spheres)
}

/// The cells around `(i, k, j)` (itself included) on an `across x across x along`
/// grid, the axis wrapping when `periodic`.
fn neighbour_cells(
    i: usize,
    k: usize,
    j: usize,
    across: usize,
    along: usize,
    periodic: bool,
) -> impl Iterator<Item = usize> {
    let near = |c: usize, n: usize| c.saturating_sub(1)..(c + 2).min(n);
    let rows: Vec<usize> = if periodic && along >= 3 {
        vec![(j + along - 1) % along, j, (j + 1) % along]
    } else {
        near(j, along).collect()
    };
    let (is, ks) = (near(i, across), near(k, across));
    rows.into_iter().flat_map(move |j| {
        let is = is.clone();
        ks.clone()
            .flat_map(move |k| is.clone().map(move |i| (j * across + k) * across + i))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::Axial;
    use crate::pipe3d::Shape;

    #[test]
    fn a_random_start_has_no_overlaps_stays_inside_fills_the_pipe_evenly_and_repeats() {
        // The paper's loading (solids fraction 0.2356) at random in the round pipe.
        let d = 0.003;
        let pipe = Pipe3 {
            shape: Shape::Round,
            width: 0.06,
            height: 0.9,
            axial: Axial::Periodic,
        };
        let s = random(&pipe, d, 42_412, &mut Random::new(7)).unwrap();
        assert_eq!(s.len(), 42_412);
        assert!((0..s.len()).all(|k| pipe.holds(0.5 * d, s.x[k], s.z[k], 0.0)));
        let mut list = crate::pipe3d::neighbours::NeighbourList::default();
        list.build(&pipe, &s, d, 0.1 * d);
        let closest = list
            .pairs()
            .iter()
            .map(|&(a, b)| {
                let (a, b) = (a as usize, b as usize);
                let dy = pipe.nearest_image(s.y[a] - s.y[b]);
                ((s.x[a] - s.x[b]).powi(2) + dy * dy + (s.z[a] - s.z[b]).powi(2)).sqrt()
            })
            .fold(f64::INFINITY, f64::min);
        assert!(closest >= d, "closest pair {closest}");
        // Each tenth of the pipe holds a tenth of the spheres: binomial spread
        // sqrt(0.09 N) = 62, asserted within 5 of it (310).
        for tenth in 0..10 {
            let (low, high) = (0.09 * tenth as f64, 0.09 * (tenth + 1) as f64);
            let here = s.y.iter().filter(|&&y| (low..high).contains(&y)).count();
            assert!(
                (here as f64 - 4241.2).abs() < 310.0,
                "tenth {tenth}: {here}"
            );
        }
        // The same seed, the same spheres; another, others.
        let again = random(&pipe, d, 42_412, &mut Random::new(7)).unwrap();
        assert_eq!(again.x, s.x);
        let other = random(&pipe, d, 42_412, &mut Random::new(8)).unwrap();
        assert_ne!(other.x, s.x);
    }

    #[test]
    fn the_close_packing_has_no_overlaps_stays_inside_and_is_dense() {
        // The paper's loading in the round pipe and the duct: every sphere inside, no two
        // closer than d, the densest part of the bed near FCC's 0.7405 (less at the
        // wall), filled from the bottom.
        let d = 0.003;
        for (shape, count) in [(Shape::Round, 42_412), (Shape::Square, 54_000)] {
            let pipe = Pipe3 {
                shape,
                width: 0.06,
                height: 0.9,
                axial: Axial::Periodic,
            };
            assert!(close_packed_capacity(&pipe, d) >= count);
            let s = close_packed(&pipe, d, count).unwrap();
            assert!((0..s.len()).all(|k| pipe.holds(0.5 * d, s.x[k], s.z[k], 0.0)));
            let mut list = crate::pipe3d::neighbours::NeighbourList::default();
            list.build(&pipe, &s, d, 0.1 * d);
            let closest = list
                .pairs()
                .iter()
                .map(|&(a, b)| {
                    let (a, b) = (a as usize, b as usize);
                    let dy = pipe.nearest_image(s.y[a] - s.y[b]);
                    ((s.x[a] - s.x[b]).powi(2) + dy * dy + (s.z[a] - s.z[b]).powi(2)).sqrt()
                })
                .fold(f64::INFINITY, f64::min);
            assert!(
                closest >= d && closest < d * (1.0 + 1e-8),
                "{shape:?}: {closest}"
            );
            let top = s.y.iter().cloned().fold(0.0, f64::max);
            let solids = count as f64 * std::f64::consts::PI * d.powi(3)
                / 6.0
                / (pipe.cross_section() * (top + 0.5 * d));
            assert!(
                (0.6..0.7405).contains(&solids),
                "{shape:?}: bed solids fraction {solids}"
            );
        }
    }
}
