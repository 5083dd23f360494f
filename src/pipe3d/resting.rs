//! Resting contacts in 3-D: the slice's contact solve (`collisions/resting.rs`,
//! docs/model.md §2.6) for spheres in a pipe, with friction and spin as vectors.
//!
//! Each step, after the suspension kick: the contacts with a gap `s <= 0.02 d_p` that
//! approach no faster than the resting speed `v_rest = 200 (|a_a|_1 + |a_b|_1) dt`, or
//! that carried an impulse in the last step, get accumulated impulses per unit mass,
//! normal `J >= 0` and tangential `T` (a vector in the contact plane, `|T| <= mu J`),
//! by projected Gauss-Seidel, so that `v_n >= b` (`b = 0` touching, `-s / 2 dt` for a
//! gap):
//!
//! ```text
//! J <- max(J + omega (b - v_n) / w_n, 0)        w_n = 2 a pair, 1 a wall
//! T <- clip_{|T| <= mu J}(T - u_t / w_t)       w_t = w_n (1 + 1/K), K = 2/5
//! u = v_a - v_b - R (w_a + w_b) x n             (a wall: u = v_a - R w_a x n)
//! ```
//!
//! with `n` from `b` to `a` at the start of the step; a tangential impulse `dT` turns
//! both partners by `-(n x dT) / (K R)`. Pair impulses are equal and opposite, so
//! momentum is conserved to round-off; the angular momentum about each contact point
//! too. Sweeps run forward and back in the order of the lower partner's height, then
//! the contact's ids, so nothing depends on where the spheres are stored; they are
//! warm-started from the last step's impulses of the same contacts (by ids) and stop
//! when no update changes a contact velocity by more than `1e-2 max |a|_1 dt`, or after
//! `contact_sweeps`. If the kinetic energy ends above that of the free velocities
//! (warm start, a friction bound that shrank), the step's velocity changes are scaled
//! back along the line to the free ones, to the least energy on it.
//!
//! After the flight, pairs closer than `1.02 d_p` are pushed apart to contact along
//! their line of centres, half each, in the same order, until no overlap exceeds
//! `1e-4 d_p` (positions only; centres kept inside the walls).
//!
//! Spheres asleep (`collisions/sleep.rs`) are held still: contacts among them and with
//! the walls are left out, and an awake partner meets one as a wall.

use super::geometry::{wall_axial_velocity, Pipe3, Shape, FLOOR, LID};
use super::neighbours::NeighbourList;
use super::particles::Spheres;
use super::stepper::WALL;
use crate::collisions::{height_key, speculative};
use crate::particles::INERTIA_FACTOR;
use serde::{Deserialize, Serialize};

/// Relative stopping tolerance of the sweeps, as the slice's.
const TOLERANCE: f64 = 1e-2;
/// Over-relaxation of the normal updates, as the slice's.
const RELAXATION: f64 = 1.5;
/// `v_rest = RESTING_STEPS (|a_a|_1 + |a_b|_1) dt`, as the slice's.
const RESTING_STEPS: f64 = 200.0;
/// Overlap / d_p left by the position correction; a gap below it is touching.
const POSITION_TOLERANCE: f64 = 1e-4;
/// Contacts enter the solve, and pairs the position correction, within `(NEAR - 1) d_p`.
pub(super) const NEAR: f64 = 1.02;

/// One contact: spheres in slots `a` and `b` (or wall `WALL + w`), `a` the smaller id.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Contact {
    a: u32,
    b: u32,
    /// `id_a << 32 | id_b` (or `WALL + w`): the contact across steps.
    key: u64,
    /// Unit normal from `b` to `a` (into the pipe for a wall).
    n: [f64; 3],
    bound: f64,
    impulse: f64,
    friction: f64,
    tangential: [f64; 3],
    /// Partners held still (asleep): bit 0 `a`, bit 1 `b`. A held partner is a wall
    /// to the other: it takes no impulse.
    held: u8,
    /// Rolling resistance: the bound's factor `mu_r R_eff` [m] and the accumulated
    /// angular impulse per unit mass `L` [m^2/s] (`a` turns by `-L / (K R^2)`, `b` by
    /// `+L / (K R^2)`).
    rolling_reach: f64,
    rolling: [f64; 3],
    /// The lower partner's height along `up`, as a key: the sweeps' order.
    lower: u64,
    /// The partner's axial velocity [m/s]: a sliding side wall's, else 0.
    partner_axial: f64,
}

/// A contact's impulses of the last step, its warm start (part of a checkpoint).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactImpulse3 {
    /// `id_a << 32 | id_b`, or `id_a << 32 | WALL + w`.
    pub key: u64,
    /// Normal impulse per unit mass [m/s], `> 0`.
    pub normal: f64,
    /// Tangential impulse per unit mass [m/s].
    pub tangential: [f64; 3],
    /// Rolling resistance's angular impulse per unit mass [m^2/s].
    pub rolling: [f64; 3],
}

impl crate::collisions::sleep::KeptContact for ContactImpulse3 {
    const WALL: u32 = WALL;
    fn key(&self) -> u64 {
        self.key
    }
    fn scale(&mut self, ratio: f64) {
        self.normal *= ratio;
        self.tangential = self.tangential.map(|t| t * ratio);
        self.rolling = self.rolling.map(|l| l * ratio);
    }
}

/// What one solve did.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct SolveReport {
    pub contacts: u64,
    pub sweeps: u64,
    pub restarts: u64,
    /// Axial momentum per unit mass the side walls and the floor gave [m/s].
    pub side_wall_axial: f64,
    pub floor_axial: f64,
}

/// The laws the solve needs.
#[derive(Debug, Clone, Copy)]
pub(super) struct Solve {
    pub diameter: f64,
    pub pair_friction: f64,
    pub wall_friction: f64,
    pub sweeps: u32,
    pub dt: f64,
    /// Constant rolling resistance mu_r.
    pub rolling: f64,
    /// Unit vector against gravity: the sweeps' order is bottom-up along it.
    pub up: [f64; 3],
    /// Axial velocity of the side walls [m/s] (the floor and the lid stay at rest).
    pub wall_velocity: f64,
}

/// The height of `p` along `up`, as an order key.
#[inline]
fn height_along(up: [f64; 3], p: [f64; 3]) -> u64 {
    height_key(dot(up, p))
}

/// Workspaces and the warm start of the 3-D contact solve.
#[derive(Debug, Clone, Default)]
pub(super) struct ContactSolver3 {
    contacts: Vec<Contact>,
    /// The last step's nonzero impulses, by key (increasing).
    pub previous: Vec<ContactImpulse3>,
    /// `[v, w]` of every sphere before the solve.
    free: Vec<[f64; 6]>,
    /// `|a|_1 dt` of each sphere [m/s].
    pub kick: Vec<f64>,
    /// Position correction: (height key, pair key, a, b).
    near: Vec<(u64, u64, u32, u32)>,
    /// Positions of the near pairs' spheres before the correction.
    start: Vec<[f64; 3]>,
}

#[inline]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The walls within `reach` of a sphere centred at `p`: `(wall, gap, inward normal)`.
fn walls_near(
    pipe: &Pipe3,
    r: f64,
    p: [f64; 3],
    reach: f64,
    mut visit: impl FnMut(u32, f64, [f64; 3]),
) {
    let [x, y, z] = p;
    match pipe.shape {
        Shape::Square => {
            let far = pipe.width - r;
            let planes = [
                (x - r, [1.0, 0.0, 0.0]),
                (far - x, [-1.0, 0.0, 0.0]),
                (z - r, [0.0, 0.0, 1.0]),
                (far - z, [0.0, 0.0, -1.0]),
            ];
            for (w, (gap, n)) in planes.into_iter().enumerate() {
                if gap <= reach {
                    visit(w as u32, gap, n);
                }
            }
        }
        Shape::Round => {
            let gap = pipe.side_gap(r, x, z);
            if gap <= reach {
                let (nx, nz) = pipe.side_normal(0, x, z);
                visit(0, gap, [nx, 0.0, nz]);
            }
        }
    }
    if !pipe.is_periodic() {
        if y - r <= reach {
            visit(FLOOR, y - r, [0.0, 1.0, 0.0]);
        }
        if pipe.height - r - y <= reach {
            visit(LID, pipe.height - r - y, [0.0, -1.0, 0.0]);
        }
    }
}

impl ContactSolver3 {
    /// The velocity solve of a step, after the kick (`self.kick` set): returns what it
    /// did. The neighbour list must hold every pair and wall within `(NEAR - 1) d_p`.
    /// `asleep[k]` (empty: none) marks the spheres held still: their contacts with one
    /// another and with the walls are left out, and they take no impulse.
    pub fn solve(
        &mut self,
        s: &mut Spheres,
        pipe: &Pipe3,
        list: &NeighbourList,
        law: Solve,
        asleep: &[bool],
    ) -> SolveReport {
        let mut report = SolveReport::default();
        self.gather(s, pipe, list, law, asleep);
        report.contacts = self.contacts.len() as u64;
        if self.contacts.is_empty() {
            self.previous.clear();
            return report;
        }
        let radius = 0.5 * law.diameter;
        let n = s.len();
        self.free.clear();
        self.free
            .extend((0..n).map(|k| [s.vx[k], s.vy[k], s.vz[k], s.wx[k], s.wy[k], s.wz[k]]));
        // The warm start: the last step's impulses of the same contacts.
        for c in &self.contacts {
            apply(s, c, c.impulse, c.tangential, radius);
            if c.rolling_reach > 0.0 {
                turn(s, c, c.rolling, radius);
            }
        }
        let largest_kick = self.kick.iter().fold(0.0f64, |m, &k| m.max(k));
        let tolerance = TOLERANCE * largest_kick;
        let spin_weight = INERTIA_FACTOR * radius * radius;
        report.sweeps = self.sweeps(s, radius, law.sweeps, tolerance);
        let scale = if energy(s, spin_weight) > free_energy(&self.free, spin_weight) {
            report.restarts = 1;
            self.scale_back(s, spin_weight)
        } else {
            1.0
        };
        for c in self.contacts.iter().filter(|c| c.b >= WALL) {
            let axial = scale * (c.impulse * c.n[1] + c.tangential[1]);
            match c.b - WALL {
                FLOOR => report.floor_axial += axial,
                LID => {}
                _ => report.side_wall_axial += axial,
            }
        }
        self.previous.clear();
        let kept = self.contacts.iter().filter(|c| c.impulse > 0.0);
        self.previous.extend(kept.map(|c| ContactImpulse3 {
            key: c.key,
            normal: c.impulse,
            tangential: c.tangential,
            rolling: c.rolling,
        }));
        self.previous.sort_unstable_by_key(|c| c.key);
        report
    }

    /// The solve's contacts between spheres, as slots.
    pub fn pairs(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        (self.contacts.iter().filter(|c| c.b < WALL)).map(|c| (c.a, c.b))
    }

    /// The solve's wall contacts: the sphere's slot, the wall, and the axial impulse
    /// per unit mass [m/s] it gave.
    pub fn walls(&self) -> impl Iterator<Item = (u32, u32, f64)> + '_ {
        let walls = self.contacts.iter().filter(|c| c.b >= WALL);
        walls.map(|c| (c.a, c.b - WALL, c.impulse * c.n[1] + c.tangential[1]))
    }

    /// The sleepers (slots) an awake sphere leaned on in the solve.
    pub fn leaned_on(&self) -> impl Iterator<Item = u32> + '_ {
        let leaned = self
            .contacts
            .iter()
            .filter(|c| c.held != 0 && c.impulse > 0.0);
        leaned.map(|c| if c.held & 1 != 0 { c.a } else { c.b })
    }

    /// The contacts of the solve in sweep order, with their warm starts.
    fn gather(
        &mut self,
        s: &Spheres,
        pipe: &Pipe3,
        list: &NeighbourList,
        law: Solve,
        asleep: &[bool],
    ) {
        let sleeps = |k: usize| asleep.get(k).copied().unwrap_or(false);
        let d = law.diameter;
        let r = 0.5 * d;
        let reach = (NEAR - 1.0) * d;
        let touching = POSITION_TOLERANCE * d;
        let previous = &self.previous;
        let memory = |key: u64| {
            previous
                .binary_search_by_key(&key, |c| c.key)
                .ok()
                .map(|i| previous[i])
        };
        let kick = &self.kick;
        let contacts = &mut self.contacts;
        contacts.clear();
        let height = |k: usize| height_along(law.up, s.position(k));
        let mut add = |a: usize,
                       b: u32,
                       key: u64,
                       gap: f64,
                       n: [f64; 3],
                       approach: f64,
                       resting: f64,
                       friction: f64,
                       held: u8,
                       partner_axial: f64| {
            let saved = memory(key);
            if -approach > resting && saved.is_none() {
                return;
            }
            let rolling = saved.map_or([0.0; 3], |c| c.rolling);
            let (impulse, tangential) = saved.map_or((0.0, [0.0; 3]), |c| {
                // The old tangential impulse in the new contact plane, within the cone.
                let t = c.tangential;
                let along = dot(t, n);
                let t = [
                    t[0] - along * n[0],
                    t[1] - along * n[1],
                    t[2] - along * n[2],
                ];
                (c.normal, within(t, friction * c.normal))
            });
            contacts.push(Contact {
                a: a as u32,
                b,
                key,
                n,
                bound: speculative(gap, touching, law.dt),
                impulse,
                friction,
                tangential,
                held,
                rolling_reach: 0.0,
                rolling,
                lower: if b >= WALL {
                    height(a)
                } else {
                    height(a).min(height(b as usize))
                },
                partner_axial,
            });
        };
        for &pair in list.pairs() {
            let (a, b, k) = by_id(s, pipe, pair);
            let distance = dot(k, k).sqrt();
            if distance - d > reach || distance == 0.0 {
                continue;
            }
            let held = u8::from(sleeps(a)) | u8::from(sleeps(b)) << 1;
            if held == 3 {
                continue;
            }
            let n = k.map(|v| v / distance);
            let g = [s.vx[a] - s.vx[b], s.vy[a] - s.vy[b], s.vz[a] - s.vz[b]];
            let key = (s.id[a] as u64) << 32 | s.id[b] as u64;
            let resting = RESTING_STEPS * (kick[a] + kick[b]);
            add(
                a,
                b as u32,
                key,
                distance - d,
                n,
                dot(g, n),
                resting,
                law.pair_friction,
                held,
                0.0,
            );
        }
        for &k in list.near_walls() {
            let k = k as usize;
            if sleeps(k) {
                continue; // its island hands its walls their load
            }
            let v = [s.vx[k], s.vy[k], s.vz[k]];
            let resting = 2.0 * RESTING_STEPS * kick[k];
            walls_near(pipe, r, [s.x[k], s.y[k], s.z[k]], reach, |w, gap, n| {
                let key = (s.id[k] as u64) << 32 | (WALL + w) as u64;
                add(
                    k,
                    WALL + w,
                    key,
                    gap,
                    n,
                    dot(v, n),
                    resting,
                    law.wall_friction,
                    0,
                    wall_axial_velocity(w, law.wall_velocity),
                );
            });
        }
        // Rolling resistance: R_eff = R/2 between two spheres, R against a wall; the
        // last step's angular impulse, within its bound, is the warm start.
        if law.rolling > 0.0 {
            for c in contacts.iter_mut() {
                let reach = if c.b >= WALL { r } else { 0.5 * r };
                c.rolling_reach = law.rolling * reach;
                c.rolling = within(c.rolling, c.rolling_reach * c.impulse);
            }
        }
        // Bottom-up by the lower partner, then by key: no dependence on the slots.
        contacts.sort_unstable_by_key(|c| (c.lower, c.key));
    }

    /// Symmetric projected Gauss-Seidel sweeps; returns how many ran.
    fn sweeps(&mut self, s: &mut Spheres, radius: f64, limit: u32, tolerance: f64) -> u64 {
        let count = self.contacts.len();
        let spin_factor = 1.0 + 1.0 / INERTIA_FACTOR;
        for sweep in 1..=limit {
            let mut largest = 0.0f64;
            let forward = sweep % 2 == 1;
            for i in 0..count {
                let c = &mut self.contacts[if forward { i } else { count - 1 - i }];
                let wall = c.b >= WALL || c.held != 0;
                let u = contact_velocity(s, c, radius);
                let along = dot(u, c.n);
                let weight = if wall { 1.0 } else { 2.0 };
                let step = RELAXATION * (c.bound - along) / weight;
                let impulse = (c.impulse + step).max(0.0);
                let change = impulse - c.impulse;
                c.impulse = impulse;
                largest = largest.max((change * weight).abs());
                // The normal impulse changes `u` along `n` only: the slip is `u`'s
                // tangential part from before it, and both go on in one update.
                let mut tangential_change = [0.0; 3];
                if c.friction > 0.0 {
                    let slip = [
                        u[0] - along * c.n[0],
                        u[1] - along * c.n[1],
                        u[2] - along * c.n[2],
                    ];
                    let w_t = weight * spin_factor;
                    let t = [
                        c.tangential[0] - slip[0] / w_t,
                        c.tangential[1] - slip[1] / w_t,
                        c.tangential[2] - slip[2] / w_t,
                    ];
                    let t = within(t, c.friction * c.impulse);
                    let dt_ = [
                        t[0] - c.tangential[0],
                        t[1] - c.tangential[1],
                        t[2] - c.tangential[2],
                    ];
                    c.tangential = t;
                    largest = largest.max(dot(dt_, dt_).sqrt() * w_t);
                    tangential_change = dt_;
                }
                apply(s, c, change, tangential_change, radius);
                if c.rolling_reach > 0.0 {
                    let change = resist_rolling(s, c, weight, radius);
                    largest = largest.max(change);
                }
            }
            if largest <= tolerance {
                return sweep as u64;
            }
        }
        limit as u64
    }

    /// Scales the solve's changes of velocity and spin by the `t` in `[0, 1]` of least
    /// kinetic energy on the line from the free state; returns `t`. The unscaled
    /// impulses stay the next warm start (as in the slice).
    fn scale_back(&mut self, s: &mut Spheres, spin_weight: f64) -> f64 {
        let (mut along, mut squared) = (0.0, 0.0);
        for (k, free) in self.free.iter().enumerate() {
            let now = state(s, k);
            for i in 0..6 {
                let w = if i < 3 { 1.0 } else { spin_weight };
                let change = now[i] - free[i];
                along += w * free[i] * change;
                squared += w * change * change;
            }
        }
        let t = if squared > 0.0 {
            (-along / squared).clamp(0.0, 1.0)
        } else {
            0.0
        };
        for (k, free) in self.free.iter().enumerate() {
            let now = state(s, k);
            let v: [f64; 6] = std::array::from_fn(|i| free[i] + t * (now[i] - free[i]));
            (s.vx[k], s.vy[k], s.vz[k]) = (v[0], v[1], v[2]);
            (s.wx[k], s.wy[k], s.wz[k]) = (v[3], v[4], v[5]);
        }
        t
    }

    /// Position correction after the flight: pushes apart the pairs closer than
    /// `NEAR d_p` until no overlap exceeds `1e-4 d_p` (or `sweeps` passes); returns the
    /// largest distance a sphere moved from its position before the correction [m].
    /// Sleepers (`asleep`, empty: none) stay put: pairs of two are left out, and the
    /// awake partner of one takes the whole push.
    pub fn correct_positions(
        &mut self,
        s: &mut Spheres,
        pipe: &Pipe3,
        list: &NeighbourList,
        (diameter, up): (f64, [f64; 3]),
        sweeps: u32,
        asleep: &[bool],
    ) -> f64 {
        let d = diameter;
        let r = 0.5 * d;
        let near2 = (NEAR * d) * (NEAR * d);
        let sleeps = |k: usize| asleep.get(k).copied().unwrap_or(false);
        self.near.clear();
        for &pair in list.pairs() {
            let (a, b, k) = by_id(s, pipe, pair);
            if sleeps(a) && sleeps(b) {
                continue;
            }
            if dot(k, k) < near2 {
                let key = (s.id[a] as u64) << 32 | s.id[b] as u64;
                let lower = height_along(up, s.position(a)).min(height_along(up, s.position(b)));
                self.near.push((lower, key, a as u32, b as u32));
            }
        }
        self.near.sort_unstable();
        self.start.clear();
        let partners = self.near.iter().flat_map(|&(_, _, a, b)| [a, b]);
        (self.start).extend(partners.map(|k| [s.x[k as usize], s.y[k as usize], s.z[k as usize]]));
        let start = &self.start;
        let tolerance = POSITION_TOLERANCE * d;
        for _ in 0..sweeps {
            let mut worst = 0.0f64;
            for &(_, _, a, b) in &self.near {
                let (a, b) = (a as usize, b as usize);
                let k = [
                    s.x[a] - s.x[b],
                    pipe.nearest_image(s.y[a] - s.y[b]),
                    s.z[a] - s.z[b],
                ];
                let distance = dot(k, k).sqrt();
                let overlap = d - distance;
                if overlap <= tolerance || distance == 0.0 {
                    continue;
                }
                worst = worst.max(overlap);
                let push = k.map(|v| 0.5 * overlap * v / distance);
                let (share_a, share_b) = match (sleeps(a), sleeps(b)) {
                    (true, _) => (0.0, -2.0),
                    (_, true) => (2.0, 0.0),
                    _ => (1.0, -1.0),
                };
                for (m, sign) in [(a, share_a), (b, share_b)] {
                    if sign == 0.0 {
                        continue;
                    }
                    s.x[m] += sign * push[0];
                    s.y[m] += sign * push[1];
                    s.z[m] += sign * push[2];
                    (s.x[m], s.z[m]) = pipe.keep_inside(r, s.x[m], s.z[m]);
                    s.y[m] = if pipe.is_periodic() {
                        pipe.wrap_y(s.y[m])
                    } else {
                        s.y[m].clamp(r, pipe.height - r)
                    };
                }
            }
            if worst <= tolerance {
                break;
            }
        }
        let moved = self.near.iter().flat_map(|&(_, _, a, b)| [a, b]).zip(start);
        moved.fold(0.0f64, |m, (k, p)| {
            let k = k as usize;
            let dy = pipe.nearest_image(s.y[k] - p[1]);
            let (dx, dz) = (s.x[k] - p[0], s.z[k] - p[2]);
            m.max((dx * dx + dy * dy + dz * dz).sqrt())
        })
    }
}

/// A pair of the list as `(a, b, x_a - x_b)`, `a` the smaller id (the nearest image
/// along a periodic axis).
#[inline]
fn by_id(s: &Spheres, pipe: &Pipe3, (p, q): (u32, u32)) -> (usize, usize, [f64; 3]) {
    let (p, q) = (p as usize, q as usize);
    let (a, b) = if s.id[p] < s.id[q] { (p, q) } else { (q, p) };
    let k = [
        s.x[a] - s.x[b],
        pipe.nearest_image(s.y[a] - s.y[b]),
        s.z[a] - s.z[b],
    ];
    (a, b, k)
}

/// `[v, w]` of sphere `k`.
#[inline]
fn state(s: &Spheres, k: usize) -> [f64; 6] {
    [s.vx[k], s.vy[k], s.vz[k], s.wx[k], s.wy[k], s.wz[k]]
}

/// Relative velocity at the contact point, `u = v_a - v_b - R (w_a + w_b) x n` (a
/// wall: `v_a - V_w e_y - R w_a x n`, `V_w` its axial velocity).
#[inline]
fn contact_velocity(s: &Spheres, c: &Contact, radius: f64) -> [f64; 3] {
    let a = c.a as usize;
    let (mut v, mut w) = (
        [s.vx[a], s.vy[a] - c.partner_axial, s.vz[a]],
        [s.wx[a], s.wy[a], s.wz[a]],
    );
    if c.b < WALL {
        let b = c.b as usize;
        v = [v[0] - s.vx[b], v[1] - s.vy[b], v[2] - s.vz[b]];
        w = [w[0] + s.wx[b], w[1] + s.wy[b], w[2] + s.wz[b]];
    }
    let spin = cross(w, c.n);
    [
        v[0] - radius * spin[0],
        v[1] - radius * spin[1],
        v[2] - radius * spin[2],
    ]
}

/// Applies a normal impulse `j` and a tangential `t` (per unit mass) at contact `c`:
/// `v_a += j n + t`, `v_b -= j n + t`, both spins `-(n x t) / (K R)`.
#[inline]
fn apply(s: &mut Spheres, c: &Contact, j: f64, t: [f64; 3], radius: f64) {
    let a = c.a as usize;
    let dv = [j * c.n[0] + t[0], j * c.n[1] + t[1], j * c.n[2] + t[2]];
    let turn = cross(c.n, t).map(|v| -v / (INERTIA_FACTOR * radius));
    if c.held & 1 == 0 {
        s.vx[a] += dv[0];
        s.vy[a] += dv[1];
        s.vz[a] += dv[2];
        s.wx[a] += turn[0];
        s.wy[a] += turn[1];
        s.wz[a] += turn[2];
    }
    if c.b < WALL && c.held & 2 == 0 {
        let b = c.b as usize;
        s.vx[b] -= dv[0];
        s.vy[b] -= dv[1];
        s.vz[b] -= dv[2];
        s.wx[b] += turn[0];
        s.wy[b] += turn[1];
        s.wz[b] += turn[2];
    }
}

/// One projected update of contact `c`'s rolling resistance: the angular impulse `L`
/// that would stop the partners' relative spin `w_rel = w_a - w_b` (a wall: `w_a`),
/// `L <- clip_{|L| <= mu_r R_eff J}(L + w_rel K R^2 / w)` (Lethe's constant model,
/// torque `mu_r R_eff F_n` against `w_rel`, as an impulse over the step). Returns the
/// change of `w_rel` times `R` [m/s], for the stopping test.
#[inline]
fn resist_rolling(s: &mut Spheres, c: &mut Contact, weight: f64, radius: f64) -> f64 {
    let a = c.a as usize;
    let mut relative = [s.wx[a], s.wy[a], s.wz[a]];
    if c.b < WALL {
        let b = c.b as usize;
        relative = [
            relative[0] - s.wx[b],
            relative[1] - s.wy[b],
            relative[2] - s.wz[b],
        ];
    }
    let inertia = INERTIA_FACTOR * radius * radius;
    let l = std::array::from_fn::<f64, 3, _>(|i| c.rolling[i] + relative[i] * inertia / weight);
    let l = within(l, c.rolling_reach * c.impulse);
    let dl = [
        l[0] - c.rolling[0],
        l[1] - c.rolling[1],
        l[2] - c.rolling[2],
    ];
    c.rolling = l;
    turn(s, c, dl, radius);
    dot(dl, dl).sqrt() / inertia * weight * radius
}

/// `v` scaled back onto the disk `|v| <= bound` if it lies beyond (friction's cone,
/// rolling resistance's bound).
#[inline]
fn within(v: [f64; 3], bound: f64) -> [f64; 3] {
    let size = dot(v, v).sqrt();
    if size > bound {
        v.map(|x| x * bound / size)
    } else {
        v
    }
}

/// Turns contact `c`'s partners by the rolling angular impulse `dl`: `w_a -= dl / (K R^2)`,
/// `w_b += dl / (K R^2)` (a held partner or a wall takes nothing).
#[inline]
fn turn(s: &mut Spheres, c: &Contact, dl: [f64; 3], radius: f64) {
    let turn = dl.map(|v| v / (INERTIA_FACTOR * radius * radius));
    let a = c.a as usize;
    if c.held & 1 == 0 {
        s.wx[a] -= turn[0];
        s.wy[a] -= turn[1];
        s.wz[a] -= turn[2];
    }
    if c.b < WALL && c.held & 2 == 0 {
        let b = c.b as usize;
        s.wx[b] += turn[0];
        s.wy[b] += turn[1];
        s.wz[b] += turn[2];
    }
}

/// `1/2 sum (|v|^2 + K R^2 |w|^2)` per unit mass [m^2/s^2].
fn energy(s: &Spheres, spin_weight: f64) -> f64 {
    (0..s.len())
        .map(|k| {
            let v = state(s, k);
            v[0] * v[0]
                + v[1] * v[1]
                + v[2] * v[2]
                + spin_weight * (v[3] * v[3] + v[4] * v[4] + v[5] * v[5])
        })
        .sum::<f64>()
        * 0.5
}

fn free_energy(free: &[[f64; 6]], spin_weight: f64) -> f64 {
    free.iter()
        .map(|v| {
            v[0] * v[0]
                + v[1] * v[1]
                + v[2] * v[2]
                + spin_weight * (v[3] * v[3] + v[4] * v[4] + v[5] * v[5])
        })
        .sum::<f64>()
        * 0.5
}
