//! The particle stepper: owns the cell list and every workspace, sized at setup.
//!
//! Inside a collision sub-step of length `h` the particle arrays hold a *virtual start
//! state* `(X, V)` such that the particle is at `X + V tau + a tau^2 / 2` with velocity
//! `V + a tau` at time `tau` into the sub-step. A collision at `tau` that changes the
//! velocity by `dv` shifts `V += dv`, `X -= dv tau`; the end of the sub-step turns the
//! virtual state back into the real one. This keeps every particle on its own exact
//! trajectory without per-particle clocks.

use super::event_driven::Queued;
use super::simplified::Candidate;
use super::{rule, CollisionScheme, CollisionSettings, Flight};
use crate::particles::{CellList, Container, ParticleProperties, Particles};
use std::collections::BinaryHeap;

/// Accelerations the caller gives for one step [m/s^2] (gravity, gas forces).
#[derive(Debug, Clone, Copy)]
pub enum Forcing<'a> {
    /// The same acceleration for every particle.
    Uniform { ax: f64, ay: f64 },
    /// One acceleration per particle slot.
    PerParticle { ax: &'a [f64], ay: &'a [f64] },
}

/// What one step did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepStats {
    /// Particle-particle collisions resolved.
    pub pair_collisions: u64,
    /// Particle-wall collisions resolved (resting contacts included).
    pub wall_collisions: u64,
    /// Largest overlap found at the start of the step's collision sub-steps (the end
    /// state of the previous step), as a fraction of d_p; particle-wall included.
    pub max_overlap: f64,
    /// Collision sub-steps used (more than one only when particles move over a quarter
    /// of the cell-list margin in one step).
    pub substeps: u32,
    /// Sub-steps in which the event-driven scheme reached its event bound.
    pub event_limit_hits: u32,
}

impl StepStats {
    /// All collisions, pairs plus walls.
    pub fn collisions(&self) -> u64 {
        self.pair_collisions + self.wall_collisions
    }
}

/// Flag bits per particle and sub-step.
pub(super) const USED: u8 = 1;
pub(super) const RESTS_X: u8 = 2;
pub(super) const RESTS_Y: u8 = 4;
/// Partner code of the four walls: x = 0, x = W, y = 0, y = H.
pub(super) const WALL: u32 = u32::MAX - 3;

/// Acceleration during flight.
#[derive(Debug, Clone, Copy)]
pub(super) enum Acceleration<'a> {
    Zero,
    Uniform(f64, f64),
    PerParticle(&'a [f64], &'a [f64]),
}

impl Acceleration<'_> {
    /// Acceleration of slot `k`, without the components a wall supports.
    #[inline]
    pub(super) fn of(&self, k: usize, flags: u8) -> (f64, f64) {
        let (ax, ay) = match *self {
            Acceleration::Zero => return (0.0, 0.0),
            Acceleration::Uniform(ax, ay) => (ax, ay),
            Acceleration::PerParticle(ax, ay) => (ax[k], ay[k]),
        };
        (
            if flags & RESTS_X != 0 { 0.0 } else { ax },
            if flags & RESTS_Y != 0 { 0.0 } else { ay },
        )
    }
}

/// Advances the particle phase by one time step; see the module docs of `collisions`.
#[derive(Debug, Clone)]
pub struct ParticleStepper {
    pub(super) properties: ParticleProperties,
    pub(super) container: Container,
    pub(super) settings: CollisionSettings,
    pub(super) cells: CellList,
    pub(super) flags: Vec<u8>,
    pub(super) candidates: Vec<Candidate>,
    pub(super) queue: BinaryHeap<Queued>,
    pub(super) counts: Vec<u32>,
}

/// Cell-list cells are this much wider than d_p, the room particles may move in a step.
const CELL_MARGIN: f64 = 0.25;

impl ParticleStepper {
    /// Stepper for `count` particles; all workspaces are sized here.
    pub fn new(
        properties: ParticleProperties,
        container: Container,
        settings: CollisionSettings,
        count: usize,
    ) -> Self {
        let cells = CellList::new(&container, properties.diameter * (1.0 + CELL_MARGIN), count);
        let event_driven = settings.scheme == CollisionScheme::EventDriven;
        ParticleStepper {
            properties,
            container,
            settings,
            cells,
            flags: vec![0; count],
            candidates: Vec::with_capacity(if event_driven { 0 } else { count }),
            queue: BinaryHeap::with_capacity(if event_driven { 2 * count } else { 0 }),
            counts: vec![0; if event_driven { count } else { 0 }],
        }
    }

    /// The settings in use.
    pub fn settings(&self) -> &CollisionSettings {
        &self.settings
    }

    /// Heap bytes of the stepper's workspaces per particle (capacity included).
    pub fn bytes_per_particle(&self, count: usize) -> f64 {
        let n = count.max(1) as f64;
        self.cells.bytes_per_particle(count)
            + (self.flags.capacity()
                + self.candidates.capacity() * std::mem::size_of::<Candidate>()
                + self.queue.capacity() * std::mem::size_of::<Queued>()
                + 4 * self.counts.capacity()) as f64
                / n
    }

    /// Advances `particles` from `time` to `time + dt` under `forcing`.
    ///
    /// Panics if a per-particle forcing slice does not have one entry per particle
    /// (a programming error, not user input).
    pub fn step(
        &mut self,
        particles: &mut Particles,
        forcing: Forcing<'_>,
        dt: f64,
        time: f64,
    ) -> StepStats {
        let n = particles.len();
        if let Forcing::PerParticle { ax, ay } = forcing {
            assert!(ax.len() == n && ay.len() == n, "one acceleration per particle");
        }
        self.fit_workspaces(n);
        let acceleration = match (self.settings.flight, forcing) {
            (Flight::KickDrift, _) => {
                kick(particles, forcing, dt);
                Acceleration::Zero
            }
            (Flight::Ballistic, Forcing::Uniform { ax, ay }) => Acceleration::Uniform(ax, ay),
            (Flight::Ballistic, Forcing::PerParticle { ax, ay }) => Acceleration::PerParticle(ax, ay),
        };
        let substeps = self.substeps(particles, acceleration, dt);
        let h = dt / substeps as f64;
        let mut stats = StepStats {
            substeps,
            ..StepStats::default()
        };
        for s in 0..substeps {
            self.collision_substep(particles, acceleration, h, time + s as f64 * h, &mut stats);
        }
        stats
    }

    fn fit_workspaces(&mut self, n: usize) {
        if self.flags.len() != n {
            self.flags.resize(n, 0);
            if self.settings.scheme == CollisionScheme::EventDriven {
                self.counts.resize(n, 0);
            }
        }
    }

    /// Sub-steps so that two particles close in by at most half the cell margin, with a
    /// factor 2 for speeds raised by collisions: `4 (|v| + |a| h) h <= margin`.
    fn substeps(&self, particles: &Particles, acceleration: Acceleration<'_>, dt: f64) -> u32 {
        let mut fastest = 0.0f64;
        for k in 0..particles.len() {
            let (ax, ay) = acceleration.of(k, 0);
            let speed = particles.vx[k].abs() + particles.vy[k].abs() + (ax.abs() + ay.abs()) * dt;
            fastest = fastest.max(speed);
        }
        let margin = self.cells.range() - self.properties.diameter;
        let needed = (4.0 * fastest * dt / margin).ceil();
        if needed.is_finite() {
            needed.clamp(1.0, 1.0e6) as u32
        } else {
            1
        }
    }

    fn collision_substep(
        &mut self,
        particles: &mut Particles,
        acceleration: Acceleration<'_>,
        h: f64,
        start: f64,
        stats: &mut StepStats,
    ) {
        self.cells.build(particles);
        self.flags.iter_mut().for_each(|f| *f = 0);
        let overlap = match self.settings.scheme {
            CollisionScheme::Simplified => self.simplified(particles, acceleration, h, start, stats),
            CollisionScheme::EventDriven => self.event_driven(particles, acceleration, h, start, stats),
        };
        stats.max_overlap = stats.max_overlap.max(overlap);
        self.finish_substep(particles, acceleration, h);
    }

    /// Virtual start state -> real state at the end of the sub-step; `y` wraps.
    fn finish_substep(&self, p: &mut Particles, acceleration: Acceleration<'_>, h: f64) {
        for k in 0..p.len() {
            let (ax, ay) = acceleration.of(k, self.flags[k]);
            p.x[k] += (p.vx[k] + 0.5 * ax * h) * h;
            p.y[k] = self.container.wrap_y(p.y[k] + (p.vy[k] + 0.5 * ay * h) * h);
            p.vx[k] += ax * h;
            p.vy[k] += ay * h;
        }
    }

    /// Restitution for a collision at `time` of particles last colliding at `last_a`,
    /// `last_b`: elastic within t_c of either (TC model, Luding & McNamara 1998).
    #[inline]
    pub(super) fn restitution(&self, nominal: f64, time: f64, last_a: f64, last_b: f64) -> f64 {
        let t_c = self.settings.contact_time;
        if time - last_a < t_c || time - last_b < t_c {
            1.0
        } else {
            nominal
        }
    }

    /// Resolves the pair `(a, b)` at `tau`; returns false if it no longer approaches.
    pub(super) fn resolve_pair(
        &mut self,
        p: &mut Particles,
        acceleration: Acceleration<'_>,
        a: usize,
        b: usize,
        tau: f64,
        time: f64,
    ) -> bool {
        let (aa, ab) = (acceleration.of(a, self.flags[a]), acceleration.of(b, self.flags[b]));
        let position = |k: usize, acc: (f64, f64)| {
            (
                p.x[k] + (p.vx[k] + 0.5 * acc.0 * tau) * tau,
                p.y[k] + (p.vy[k] + 0.5 * acc.1 * tau) * tau,
            )
        };
        let (pa, pb) = (position(a, aa), position(b, ab));
        let k = (pa.0 - pb.0, self.container.nearest_image(pa.1 - pb.1));
        let va = (p.vx[a] + aa.0 * tau, p.vy[a] + aa.1 * tau);
        let vb = (p.vx[b] + ab.0 * tau, p.vy[b] + ab.1 * tau);
        let e = self.restitution(
            self.properties.restitution,
            time,
            p.last_collision[a],
            p.last_collision[b],
        );
        let Some((va2, vb2)) = rule::collide_pair(k, va, vb, e) else {
            return false;
        };
        shift(p, a, (va2.0 - va.0, va2.1 - va.1), tau);
        shift(p, b, (vb2.0 - vb.0, vb2.1 - vb.1), tau);
        p.last_collision[a] = time;
        p.last_collision[b] = time;
        true
    }

    /// Resolves particle `a` against wall `wall` (0..4) at `tau`; false if not moving in.
    pub(super) fn resolve_wall(
        &mut self,
        p: &mut Particles,
        acceleration: Acceleration<'_>,
        a: usize,
        wall: u32,
        tau: f64,
        time: f64,
    ) -> bool {
        let acc = acceleration.of(a, self.flags[a]);
        let (velocity, accel) = if wall < 2 {
            (p.vx[a] + acc.0 * tau, acc.0)
        } else {
            (p.vy[a] + acc.1 * tau, acc.1)
        };
        // Outward wall normal sign: +1 for the walls at 0, -1 for those at W and H.
        let inward = if wall % 2 == 0 { -1.0 } else { 1.0 };
        if velocity * inward < 0.0 || (velocity == 0.0 && accel * inward <= 0.0) {
            return false;
        }
        let e = self.restitution(self.properties.wall_restitution, time, p.last_collision[a], f64::MIN);
        let out = rule::wall_bounce(velocity, e);
        let push_in = accel * inward;
        p.last_collision[a] = time;
        if push_in > 0.0 && 2.0 * out.abs() <= push_in * self.settings.contact_time {
            self.rest_on_wall(p, acceleration, a, wall, tau);
        } else if wall < 2 {
            shift(p, a, (out - velocity, 0.0), tau);
        } else {
            shift(p, a, (0.0, out - velocity), tau);
        }
        true
    }

    /// The wall carries the particle for the rest of the sub-step: its wall-normal
    /// velocity and acceleration vanish from `tau` on.
    fn rest_on_wall(&mut self, p: &mut Particles, acceleration: Acceleration<'_>, a: usize, wall: u32, tau: f64) {
        let acc = acceleration.of(a, self.flags[a]);
        if wall < 2 {
            p.x[a] += (p.vx[a] + 0.5 * acc.0 * tau) * tau;
            p.vx[a] = 0.0;
            self.flags[a] |= RESTS_X;
        } else {
            p.y[a] += (p.vy[a] + 0.5 * acc.1 * tau) * tau;
            p.vy[a] = 0.0;
            self.flags[a] |= RESTS_Y;
        }
    }

    /// Gap, gap rate and half the gap acceleration of `a` to each wall at `tau`; walls
    /// `2, 3` only in a closed container. Calls `visit(wall, gap, slope, half_accel)`.
    #[inline]
    pub(super) fn for_each_wall(
        &self,
        p: &Particles,
        acceleration: Acceleration<'_>,
        a: usize,
        tau: f64,
        mut visit: impl FnMut(u32, f64, f64, f64),
    ) {
        let r = self.properties.radius();
        let acc = acceleration.of(a, self.flags[a]);
        let x = p.x[a] + (p.vx[a] + 0.5 * acc.0 * tau) * tau;
        let vx = p.vx[a] + acc.0 * tau;
        visit(0, x - r, vx, 0.5 * acc.0);
        visit(1, self.container.width - r - x, -vx, -0.5 * acc.0);
        if !self.container.is_periodic() {
            let y = p.y[a] + (p.vy[a] + 0.5 * acc.1 * tau) * tau;
            let vy = p.vy[a] + acc.1 * tau;
            visit(2, y - r, vy, 0.5 * acc.1);
            visit(3, self.container.height - r - y, -vy, -0.5 * acc.1);
        }
    }
}

/// Velocity jump `dv` at `tau` in the virtual start state: `V += dv`, `X -= dv tau`.
#[inline]
fn shift(p: &mut Particles, k: usize, dv: (f64, f64), tau: f64) {
    p.vx[k] += dv.0;
    p.vy[k] += dv.1;
    p.x[k] -= dv.0 * tau;
    p.y[k] -= dv.1 * tau;
}

/// Suspension sub-step `v += a dt`.
fn kick(p: &mut Particles, forcing: Forcing<'_>, dt: f64) {
    match forcing {
        Forcing::Uniform { ax, ay } => {
            p.vx.iter_mut().for_each(|v| *v += ax * dt);
            p.vy.iter_mut().for_each(|v| *v += ay * dt);
        }
        Forcing::PerParticle { ax, ay } => {
            p.vx.iter_mut().zip(ax).for_each(|(v, a)| *v += a * dt);
            p.vy.iter_mut().zip(ay).for_each(|(v, a)| *v += a * dt);
        }
    }
}
